// SPDX-License-Identifier: BSD-3-Clause
// pointkit generate <sphere|plane|cylinder> -o OUT: seeded synthetic clouds with known geometry,
// for demos and tests when no scan is at hand.

#include <cmath>
#include <memory>
#include <random>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::cli {

namespace {

struct GenerateOptions {
    std::string shape = "sphere";
    std::string output;
    int points = 100000;
    float size = 0.1f;  // radius of sphere/cylinder, half side of plane [m]
    float noise = 0.0f;
    unsigned seed = 1;
};

void run_generate(const GenerateOptions& opt) {
    std::mt19937 rng(opt.seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::normal_distribution<float> n(0.0f, 1.0f);
    PointCloud c;
    c.positions.reserve(static_cast<std::size_t>(opt.points));
    constexpr float kTwoPi = 6.283185307f;
    for (int i = 0; i < opt.points; ++i) {
        Eigen::Vector3f p;
        Eigen::Vector3f normal;
        if (opt.shape == "sphere") {
            const float z = 2.0f * u(rng) - 1.0f;
            const float phi = kTwoPi * u(rng);
            const float s = std::sqrt(std::max(0.0f, 1.0f - z * z));
            normal = Eigen::Vector3f(s * std::cos(phi), s * std::sin(phi), z);
            p = opt.size * normal;
        } else if (opt.shape == "cylinder") {
            const float phi = kTwoPi * u(rng);
            normal = Eigen::Vector3f(std::cos(phi), std::sin(phi), 0.0f);
            p = opt.size * normal + Eigen::Vector3f(0, 0, (2.0f * u(rng) - 1.0f) * 2.0f * opt.size);
        } else {
            normal = Eigen::Vector3f::UnitZ();
            p = Eigen::Vector3f((2.0f * u(rng) - 1.0f) * opt.size,
                                (2.0f * u(rng) - 1.0f) * opt.size, 0.0f);
        }
        if (opt.noise > 0.0f) p += opt.noise * n(rng) * normal;
        c.positions.push_back(p);
    }
    c.width = static_cast<uint32_t>(c.positions.size());
    write_point_cloud(opt.output, c);
    say(fmt::format("{}: {} points on a {} of size {} m (noise {} m, seed {})", opt.output,
                    c.size(), opt.shape, opt.size, opt.noise, opt.seed));
}

}  // namespace

void add_generate_command(CLI::App& app) {
    auto opt = std::make_shared<GenerateOptions>();
    auto* sub =
        app.add_subcommand("generate", "Write a seeded synthetic cloud with known geometry");
    sub->add_option("shape", opt->shape, "sphere | plane | cylinder")
        ->required()
        ->check(CLI::IsMember({"sphere", "plane", "cylinder"}));
    sub->add_option("-o,--output", opt->output, "Output cloud (.pcd, .ply)")->required();
    sub->add_option("-n,--points", opt->points, "Number of points")
        ->check(CLI::Range(1, 100000000));
    sub->add_option("--size", opt->size, "Radius (sphere, cylinder) or half side (plane) [m]")
        ->check(CLI::PositiveNumber);
    sub->add_option("--noise", opt->noise, "Gaussian noise along the normal, std dev [m]")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--seed", opt->seed, "Random seed");
    sub->callback([opt] { run_generate(*opt); });
}

}  // namespace pointkit::cli
