// SPDX-License-Identifier: BSD-3-Clause
// The estimator loop of RANSAC / MSAC (pcl::RandomSampleConsensus::computeModel,
// pcl::MEstimatorSampleConsensus::computeModel) and pcl::SACSegmentation's refinement step.
#include "pointkit/segmentation/sample_consensus.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>

#include "detail/sac_model.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

/// Candidates scored per task. Fixed (not derived from the thread count), so the MSAC penalty is
/// summed in the same order for any number of threads.
constexpr std::size_t kScoreChunk = 4096;
/// PCL allows 10 x max_iterations samples that give no model before giving up.
constexpr int kSkipFactor = 10;
/// Hypotheses scored per parallel region, per thread: enough to amortise the region's start-up
/// on a busy machine, few enough that little is wasted past the stopping point.
constexpr int kBatchPerThread = 4;
constexpr std::string_view kStage = "sample consensus";

std::string fmt_value(double v) {
    std::string s = std::to_string(v);
    return s;
}

void validate(const SacParams& p) {
    const auto bad = [](const std::string& name, double value, const std::string& rule) {
        throw InvalidArgument("fit_sac_model: " + name + " must be " + rule + ", got " +
                              fmt_value(value));
    };
    if (!(p.distance_threshold > 0.0f) || !std::isfinite(p.distance_threshold))
        bad("distance_threshold", p.distance_threshold, "finite and > 0");
    if (p.max_iterations < 1) bad("max_iterations", p.max_iterations, ">= 1");
    if (!(p.probability > 0.0 && p.probability < 1.0))
        bad("probability", p.probability, "in (0, 1)");
    if (!(p.normal_distance_weight >= 0.0f && p.normal_distance_weight <= 1.0f))
        bad("normal_distance_weight", p.normal_distance_weight, "in [0, 1]");
    if (p.max_refinements < 0) bad("max_refinements", p.max_refinements, ">= 0");
    if (!(p.radius_min >= 0.0f)) bad("radius_min", p.radius_min, ">= 0");
    if (!(p.radius_max >= p.radius_min)) bad("radius_max", p.radius_max, ">= radius_min");
}

std::unique_ptr<detail::SacModelImpl> make_model(const PointCloud& cloud, SacModel model,
                                                 const SacParams& params) {
    switch (model) {
        case SacModel::kPlane:
            return detail::make_plane_model(cloud, params);
        case SacModel::kSphere:
            return detail::make_sphere_model(cloud, params);
        case SacModel::kCylinder:
            return detail::make_cylinder_model(cloud, params);
        case SacModel::kLine:
            return detail::make_line_model(cloud, params);
    }
    throw InvalidArgument("fit_sac_model: unknown model " +
                          std::to_string(static_cast<int>(model)));
}

/// Points a model may use: finite, in range, with a finite normal when the model needs one.
Indices candidates_of(const PointCloud& cloud, SacModel model, std::span<const int> indices) {
    const bool need_normals = model == SacModel::kCylinder;
    if (need_normals && cloud.normals.size() != cloud.size()) {
        throw InvalidArgument("fit_sac_model: the cylinder model needs normals, the cloud has " +
                              std::to_string(cloud.normals.size()) + " for " +
                              std::to_string(cloud.size()) + " points");
    }
    const auto n = static_cast<int64_t>(cloud.size());
    const auto ok = [&](int i) {
        return is_finite(cloud.positions[static_cast<std::size_t>(i)]) &&
               (!need_normals || is_finite(cloud.normals[static_cast<std::size_t>(i)]));
    };
    Indices out;
    if (indices.empty()) {
        out.reserve(cloud.size());
        for (int64_t i = 0; i < n; ++i)
            if (ok(static_cast<int>(i))) out.push_back(static_cast<int>(i));
    } else {
        out.reserve(indices.size());
        for (const int i : indices) {
            if (i < 0 || i >= n) {
                throw InvalidArgument("fit_sac_model: index " + std::to_string(i) +
                                      " out of range for " + std::to_string(n) + " points");
            }
            if (ok(i)) out.push_back(i);
        }
    }
    return out;
}

/// Uniform integer in [0, n) from a 64-bit generator, unbiased (rejection of the remainder), so
/// the draws are the same on every standard library.
uint64_t uniform_below(std::mt19937_64& rng, uint64_t n) {
    const uint64_t limit =
        std::numeric_limits<uint64_t>::max() - std::numeric_limits<uint64_t>::max() % n;
    uint64_t x = rng();
    while (x >= limit) x = rng();
    return x % n;
}

struct Score {
    std::size_t count = 0;
    double penalty = 0.0;
};

}  // namespace

std::string_view to_string(SacStop stop) {
    switch (stop) {
        case SacStop::kProbability:
            return "probability";
        case SacStop::kMaxIterations:
            return "max-iterations";
        case SacStop::kTooManySkips:
            return "too-many-skips";
        case SacStop::kNoGoodSample:
            return "no-good-sample";
        case SacStop::kTooFewPoints:
            return "too-few-points";
    }
    return "unknown";
}

std::string_view to_string(SacModel model) {
    switch (model) {
        case SacModel::kPlane:
            return "plane";
        case SacModel::kSphere:
            return "sphere";
        case SacModel::kCylinder:
            return "cylinder";
        case SacModel::kLine:
            return "line";
    }
    return "unknown";
}

SacResult fit_sac_model(const PointCloud& cloud, SacModel model, const SacParams& params,
                        std::span<const int> indices) {
    validate(params);
    const Indices cand = candidates_of(cloud, model, indices);
    if (cand.empty()) {
        throw InvalidArgument("fit_sac_model: no usable points (" + std::to_string(cloud.size()) +
                              " points, " + std::to_string(indices.size()) +
                              " indices; need finite positions" +
                              (model == SacModel::kCylinder ? " and normals)" : ")"));
    }
    const auto impl = make_model(cloud, model, params);
    const int s = impl->sample_size();

    SacResult result;
    result.model = model;
    result.candidates = cand.size();
    if (cand.size() < static_cast<std::size_t>(s)) {
        result.stop = SacStop::kTooFewPoints;
        return result;
    }

    const std::size_t n = cand.size();
    const auto chunks = static_cast<int64_t>((n + kScoreChunk - 1) / kScoreChunk);
    const auto threshold = params.distance_threshold;
    const bool msac = params.estimator == SacEstimator::kMsac;
    const int threads = resolve_threads(params.threads);
    ParallelOptions popt;
    popt.threads = params.threads;
    popt.grain = 1;

    // Scores of a batch of hypotheses in one parallel region (one task per hypothesis and
    // chunk of candidates); partial scores are summed in chunk order, so the MSAC penalty is the
    // same for any thread count.
    std::vector<Score> partial;
    const auto score_batch = [&](const std::vector<Eigen::VectorXf>& hyps) {
        const auto h_count = static_cast<int64_t>(hyps.size());
        partial.assign(static_cast<std::size_t>(h_count * chunks), Score{});
        parallel_for(
            0, h_count * chunks,
            [&](int64_t t) {
                const int64_t h = t / chunks;
                const int64_t k = t % chunks;
                std::array<float, kScoreChunk> d{};
                const std::size_t begin = static_cast<std::size_t>(k) * kScoreChunk;
                const std::size_t len = std::min(kScoreChunk, n - begin);
                impl->distances(hyps[static_cast<std::size_t>(h)], cand.data() + begin, len,
                                d.data());
                Score sc;
                for (std::size_t i = 0; i < len; ++i) {
                    // NaN distances (a point on the cylinder axis) neither count nor score.
                    if (d[i] <= threshold) ++sc.count;
                    if (msac) sc.penalty += std::min(d[i] >= 0.0f ? d[i] : threshold, threshold);
                }
                partial[static_cast<std::size_t>(t)] = sc;
            },
            popt);
        std::vector<Score> totals(hyps.size());
        for (int64_t h = 0; h < h_count; ++h) {
            for (int64_t k = 0; k < chunks; ++k) {
                const Score& p = partial[static_cast<std::size_t>(h * chunks + k)];
                totals[static_cast<std::size_t>(h)].count += p.count;
                totals[static_cast<std::size_t>(h)].penalty += p.penalty;
            }
        }
        return totals;
    };

    // Inliers of a model, ascending (serial: it runs a few times per fit).
    const auto select = [&](const Eigen::VectorXf& c) {
        std::vector<float> d(n);
        for (std::size_t begin = 0; begin < n; begin += kScoreChunk)
            impl->distances(c, cand.data() + begin, std::min(kScoreChunk, n - begin),
                            d.data() + begin);
        Indices in;
        for (std::size_t i = 0; i < n; ++i)
            if (d[i] <= threshold) in.push_back(cand[i]);
        std::sort(in.begin(), in.end());
        return in;
    };

    std::mt19937_64 rng(params.seed);
    std::array<int, 4> sample{};
    const std::span<int> sample_span(sample.data(), static_cast<std::size_t>(s));
    const auto draw = [&]() {
        for (int check = 0; check < kMaxSampleChecks; ++check) {
            for (int j = 0; j < s; ++j) {
                bool fresh = false;
                while (!fresh) {
                    sample[static_cast<std::size_t>(j)] = cand[uniform_below(rng, n)];
                    fresh = true;
                    for (int q = 0; q < j; ++q)
                        fresh = fresh && sample[static_cast<std::size_t>(q)] !=
                                             sample[static_cast<std::size_t>(j)];
                }
            }
            if (impl->is_sample_good(sample_span)) return true;
        }
        return false;
    };

    // The adaptive number of trials k = log(1 - p) / log(1 - w^s) (Hartley & Zisserman,
    // eq. 4.18; PCL's RandomSampleConsensus), clamped away from log(0) as PCL does.
    const double log_probability = std::log(1.0 - params.probability);
    const double one_over_n = 1.0 / static_cast<double>(n);
    double k = std::numeric_limits<double>::max();
    const int max_skip = params.max_iterations * kSkipFactor;
    bool have_best = false;
    Score best;
    best.penalty = std::numeric_limits<double>::infinity();
    result.stop = SacStop::kMaxIterations;
    const bool report = params.progress != nullptr && *params.progress;

    // Hypotheses are generated in batches (the random draws do not depend on the scores) and
    // then processed in order with the serial stopping rule, so the outcome is exactly that of
    // the one-at-a-time loop; hypotheses past the stopping point are discarded.
    std::vector<Eigen::VectorXf> hyps;
    std::vector<std::array<int, 4>> hyp_samples;
    std::vector<int> hyp_skipped;  // skip count when the hypothesis was made
    Eigen::VectorXf coeff;
    bool done = false;
    while (!done) {
        const double planned = std::min(k, static_cast<double>(params.max_iterations));
        const double left = std::ceil(planned - result.iterations) + 1.0;
        const int batch = static_cast<int>(
            std::clamp(left, 1.0, static_cast<double>(kBatchPerThread * std::max(1, threads))));
        hyps.clear();
        hyp_samples.clear();
        hyp_skipped.clear();
        bool exhausted = false;
        SacStop exhausted_reason = SacStop::kNoGoodSample;
        int skipped = result.skipped;
        while (static_cast<int>(hyps.size()) < batch) {
            if (!draw()) {
                exhausted = true;
                exhausted_reason = SacStop::kNoGoodSample;
                break;
            }
            if (!impl->compute(sample_span, coeff)) {
                if (++skipped >= max_skip) {
                    exhausted = true;
                    exhausted_reason = SacStop::kTooManySkips;
                    break;
                }
                continue;
            }
            hyps.push_back(coeff);
            hyp_samples.push_back(sample);
            hyp_skipped.push_back(skipped);
        }
        const std::vector<Score> scores = score_batch(hyps);
        for (std::size_t h = 0; h < hyps.size() && !done; ++h) {
            result.skipped = hyp_skipped[h];
            const Score& sc = scores[h];
            const bool better = msac ? sc.penalty < best.penalty : sc.count > best.count;
            if (better) {
                have_best = true;
                best = sc;
                result.unrefined_coefficients = hyps[h];
                result.sample.assign(hyp_samples[h].begin(),
                                     hyp_samples[h].begin() + static_cast<std::ptrdiff_t>(s));
                const double w = static_cast<double>(sc.count) * one_over_n;
                double p_outliers = 1.0 - std::pow(w, static_cast<double>(s));
                p_outliers = std::max(std::numeric_limits<double>::epsilon(), p_outliers);
                p_outliers = std::min(1.0 - std::numeric_limits<double>::epsilon(), p_outliers);
                k = log_probability / std::log(p_outliers);
            }
            ++result.iterations;
            if (result.iterations > k) {
                result.stop = SacStop::kProbability;
                done = true;
            } else if (result.iterations >= params.max_iterations) {
                result.stop = SacStop::kMaxIterations;
                done = true;
            }
        }
        if (!done && exhausted) {
            result.skipped = skipped;
            result.stop = exhausted_reason;
            done = true;
        }
        if (report && !done) {
            report_progress(
                *params.progress,
                std::min(1.0, result.iterations /
                                  std::min(k, static_cast<double>(params.max_iterations))),
                kStage);
        }
    }
    if (!have_best) return result;

    result.score = msac ? best.penalty : static_cast<double>(best.count);
    result.coefficients = result.unrefined_coefficients;
    result.inliers = select(result.coefficients);
    if (params.refine) {
        Eigen::VectorXf refined;
        for (int round = 0; round < params.max_refinements; ++round) {
            if (!impl->refine(result.coefficients, result.inliers, refined)) break;
            Indices next = select(refined);
            result.coefficients = refined;
            result.refined = true;
            ++result.refinements;
            const bool stable = next == result.inliers;
            result.inliers = std::move(next);
            if (stable) break;
        }
    }
    result.success = true;
    if (report) report_progress(*params.progress, 1.0, kStage);
    return result;
}

std::vector<float> sac_distances(const PointCloud& cloud, SacModel model,
                                 const Eigen::VectorXf& coefficients, const SacParams& params,
                                 std::span<const int> indices) {
    validate(params);
    const auto impl = make_model(cloud, model, params);
    if (coefficients.size() != impl->coefficient_count()) {
        throw InvalidArgument("sac_distances: a " + std::string(to_string(model)) + " has " +
                              std::to_string(impl->coefficient_count()) + " coefficients, got " +
                              std::to_string(coefficients.size()));
    }
    if (model == SacModel::kCylinder && cloud.normals.size() != cloud.size())
        throw InvalidArgument("sac_distances: the cylinder model needs normals");
    Indices all(indices.empty() ? cloud.size() : 0);
    std::iota(all.begin(), all.end(), 0);
    if (indices.empty()) indices = all;
    std::vector<float> out(indices.size(), std::numeric_limits<float>::quiet_NaN());
    for (std::size_t i = 0; i < indices.size(); ++i) {
        const int idx = indices[i];
        if (idx < 0 || static_cast<std::size_t>(idx) >= cloud.size()) {
            throw InvalidArgument("sac_distances: index " + std::to_string(idx) +
                                  " out of range for " + std::to_string(cloud.size()) + " points");
        }
        if (is_finite(cloud.positions[static_cast<std::size_t>(idx)]))
            impl->distances(coefficients, &idx, 1, &out[i]);
    }
    return out;
}

}  // namespace pointkit
