// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/pcd.hpp"

#include <lzf.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "io/detail/cloud_fields.hpp"
#include "io/detail/common.hpp"
#include "pointkit/io/atomic_file.hpp"

namespace pointkit {

using io_detail::CloudAssembler;
using io_detail::fail;
using io_detail::FieldSlot;
using io_detail::Role;
using io_detail::Scalar;

namespace {

// LZF encodes at most 264 output bytes in a 3-byte back-reference, so no valid stream expands
// more than ~88x; a header claiming more is lying and is rejected before allocating.
constexpr uint64_t kMaxLzfRatio = 90;
constexpr uint64_t kMaxFieldCount = 1u << 24;  // values per field per point

// Short, printable excerpt of a header line for error messages.
std::string excerpt(std::string_view line) {
    std::string out;
    for (char c : line.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
    if (line.size() > 40) out += "...";
    return out;
}

std::optional<ScalarType> pcd_type(char type, uint64_t size) {
    switch (type) {
        case 'I':
            if (size == 1) return ScalarType::kInt8;
            if (size == 2) return ScalarType::kInt16;
            if (size == 4) return ScalarType::kInt32;
            if (size == 8) return ScalarType::kInt64;
            break;
        case 'U':
            if (size == 1) return ScalarType::kUint8;
            if (size == 2) return ScalarType::kUint16;
            if (size == 4) return ScalarType::kUint32;
            if (size == 8) return ScalarType::kUint64;
            break;
        case 'F':
            if (size == 4) return ScalarType::kFloat32;
            if (size == 8) return ScalarType::kFloat64;
            break;
        default:
            break;
    }
    return std::nullopt;
}

char pcd_type_char(ScalarType t) {
    switch (t) {
        case ScalarType::kInt8:
        case ScalarType::kInt16:
        case ScalarType::kInt32:
        case ScalarType::kInt64:
            return 'I';
        case ScalarType::kFloat32:
        case ScalarType::kFloat64:
            return 'F';
        default:
            return 'U';
    }
}

const char* encoding_name(PcdEncoding e) {
    switch (e) {
        case PcdEncoding::kAscii:
            return "ascii";
        case PcdEncoding::kBinary:
            return "binary";
        case PcdEncoding::kBinaryCompressed:
            return "binary_compressed";
    }
    return "binary";
}

std::size_t field_bytes(const FieldInfo& f) {
    return scalar_size(f.type) * static_cast<std::size_t>(f.count);
}

// Checks that the data section can hold header.points points, before anything is allocated.
void check_body_size(const PcdHeader& h, std::string_view bytes, std::string_view name) {
    const uint64_t available = bytes.size() - h.data_offset;
    uint64_t point_size = 0;
    uint64_t values = 0;
    for (const auto& f : h.fields) {
        point_size += field_bytes(f);
        values += static_cast<uint64_t>(f.count);
    }
    const uint64_t n = h.points;
    if (n == 0) return;
    switch (h.encoding) {
        case PcdEncoding::kAscii:
            // Every value needs a character and a separator (the last one may lack it).
            if (n > (available + 1) / (2 * values))
                fail(name, "truncated ascii data: " + std::to_string(n) + " points of " +
                               std::to_string(values) + " values cannot fit in " +
                               std::to_string(available) + " bytes");
            break;
        case PcdEncoding::kBinary:
            if (n > available / point_size)
                fail(name, "truncated binary data: expected " + std::to_string(n * point_size) +
                               " bytes, found " + std::to_string(available));
            break;
        case PcdEncoding::kBinaryCompressed: {
            if (available < 8)
                fail(name, "truncated binary_compressed data: missing the size words");
            uint32_t sizes[2];
            std::memcpy(sizes, bytes.data() + h.data_offset, 8);
            const uint64_t compressed = sizes[0];
            const uint64_t uncompressed = sizes[1];
            if (compressed > available - 8)
                fail(name, "truncated binary_compressed data: expected " +
                               std::to_string(compressed) + " compressed bytes, found " +
                               std::to_string(available - 8));
            if (n > std::numeric_limits<uint64_t>::max() / point_size ||
                uncompressed != n * point_size)
                fail(name, "binary_compressed: uncompressed size " + std::to_string(uncompressed) +
                               " does not match " + std::to_string(n) + " points x " +
                               std::to_string(point_size) + " bytes");
            if (uncompressed > compressed * kMaxLzfRatio + 16)
                fail(name, "binary_compressed: uncompressed size " + std::to_string(uncompressed) +
                               " is implausible for " + std::to_string(compressed) +
                               " compressed bytes");
            break;
        }
    }
}

// True when an ascii token of an F4 `rgb` field is PCL's integer form (bit pattern as uint32).
bool is_plain_integer(std::string_view token) {
    return !token.empty() &&
           std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Decodes an ascii data section, calling sink(field, point, comp, Scalar) for every value.
template <typename Sink>
void decode_ascii(const PcdHeader& h, std::string_view bytes, std::string_view name, Sink&& sink) {
    check_body_size(h, bytes, name);
    const std::size_t n = h.points;
    if (n == 0) return;
    const std::string_view data = bytes.substr(h.data_offset);
    std::size_t values = 0;
    for (const auto& f : h.fields) values += static_cast<std::size_t>(f.count);
    io_detail::LineReader lines(data);
    std::string_view line;
    std::vector<std::string_view> tokens;
    std::size_t i = 0;
    while (i < n && lines.next(line)) {
        tokens.clear();
        io_detail::Tokenizer t(line);
        for (auto tok = t.next(); !tok.empty(); tok = t.next()) tokens.push_back(tok);
        if (tokens.empty()) continue;
        if (tokens.size() != values)
            fail(name, "ascii point " + std::to_string(i) + ": expected " + std::to_string(values) +
                           " values, found " + std::to_string(tokens.size()));
        std::size_t k = 0;
        for (std::size_t f = 0; f < h.fields.size(); ++f) {
            const auto& field = h.fields[f];
            const bool rgb_bits = field.type == ScalarType::kFloat32 && (field.name == "rgb");
            for (int c = 0; c < field.count; ++c, ++k) {
                std::optional<Scalar> v;
                if (rgb_bits && is_plain_integer(tokens[k])) {
                    if (auto u = io_detail::parse_uint(tokens[k]);
                        u && *u <= std::numeric_limits<uint32_t>::max())
                        v = Scalar{ScalarType::kFloat32, *u};
                } else {
                    v = io_detail::parse_scalar(field.type, tokens[k]);
                }
                if (!v)
                    fail(name, "ascii point " + std::to_string(i) + ", field '" + field.name +
                                   "': bad number '" + excerpt(tokens[k]) + "'");
                sink(f, i, c, *v);
            }
        }
        ++i;
    }
    if (i < n)
        fail(name, "truncated ascii data: expected " + std::to_string(n) + " points, found " +
                       std::to_string(i));
}

// Decodes a binary or binary_compressed data section column by column, calling
// column(field, comp, base, stride) once per component of every field: point i's value is the
// raw little-endian scalar at base + i * stride. The per-value work is then a typed load in the
// caller's loop rather than a dispatch on field, role and type.
template <typename Column>
void decode_columns(const PcdHeader& h, std::string_view bytes, std::string_view name,
                    Column&& column) {
    check_body_size(h, bytes, name);
    const std::size_t n = h.points;
    if (n == 0) return;
    const std::string_view data = bytes.substr(h.data_offset);
    std::vector<std::size_t> offsets;
    std::size_t point_size = 0;
    for (const auto& f : h.fields) {
        offsets.push_back(point_size);
        point_size += field_bytes(f);
    }
    auto visit = [&](const char* raw, bool field_major) {
        for (std::size_t f = 0; f < h.fields.size(); ++f) {
            const std::size_t sz = scalar_size(h.fields[f].type);
            // Point-major: point i's field f starts at i * point_size + offsets[f]; field-major
            // (binary_compressed): field f occupies n * field_bytes(f) bytes from n * offsets[f].
            const char* base = raw + (field_major ? n * offsets[f] : offsets[f]);
            const std::size_t stride = field_major ? field_bytes(h.fields[f]) : point_size;
            for (int c = 0; c < h.fields[f].count; ++c)
                column(f, c, base + static_cast<std::size_t>(c) * sz, stride);
        }
    };
    if (h.encoding == PcdEncoding::kBinary) return visit(data.data(), false);
    uint32_t sizes[2];
    std::memcpy(sizes, data.data(), 8);
    // Uninitialised: LZF writes every byte, and a short result is rejected below.
    const std::unique_ptr<char[]> raw(new char[sizes[1]]);
    const unsigned got = lzf_decompress(data.data() + 8, sizes[0], raw.get(), sizes[1]);
    if (got != sizes[1])
        fail(name, "binary_compressed: corrupt LZF data (decompressed " + std::to_string(got) +
                       " of " + std::to_string(sizes[1]) + " bytes)");
    visit(raw.get(), true);
}

// Roles of the PCD fields (first occurrence of a known name with count 1; others are extras).
std::vector<FieldSlot> slots_for(const std::vector<FieldInfo>& fields,
                                 std::vector<ExtraField>& extras) {
    std::vector<FieldSlot> slots;
    std::vector<Role> used;
    for (const auto& f : fields) {
        FieldSlot s{f.name, f.type, f.count, Role::kExtra, -1, 0};
        Role r = Role::kExtra;
        if (f.name == "_") {
            r = Role::kSkip;
        } else if (f.count == 1) {
            if (f.name == "x")
                r = Role::kX;
            else if (f.name == "y")
                r = Role::kY;
            else if (f.name == "z")
                r = Role::kZ;
            else if (f.name == "normal_x")
                r = Role::kNx;
            else if (f.name == "normal_y")
                r = Role::kNy;
            else if (f.name == "normal_z")
                r = Role::kNz;
            else if (f.name == "curvature")
                r = Role::kCurvature;
            else if ((f.name == "rgb" || f.name == "rgba") && scalar_size(f.type) == 4 &&
                     f.type != ScalarType::kInt32)
                r = Role::kRgb;
            else if (f.name == "intensity")
                r = Role::kIntensity;
            else if (f.name == "label")
                r = Role::kLabel;
            if (r != Role::kExtra && std::find(used.begin(), used.end(), r) != used.end())
                r = Role::kExtra;  // a duplicate keeps its values as an extra field
        }
        if (r != Role::kExtra && r != Role::kSkip) used.push_back(r);
        s.role = r;
        if (r == Role::kExtra) {
            s.extra = static_cast<int>(extras.size());
            extras.push_back(ExtraField{f.name, f.type, f.count, {}});
        }
        slots.push_back(std::move(s));
    }
    return slots;
}

// Writer side: fields and a getter, encoded in one of the three encodings.
struct OutField {
    std::string name;
    ScalarType type;
    int count;
};

// `get(field, point, comp)` gives one value (ascii); `column(field, comp, base, stride)` writes
// that component for every point as raw little-endian scalars at base + i * stride (binary).
template <typename Getter, typename Column>
std::string encode(const std::vector<OutField>& fields, std::size_t n, uint32_t width,
                   uint32_t height, const Eigen::Vector3f& origin, const Eigen::Quaternionf& q,
                   PcdEncoding encoding, Getter&& get, Column&& column) {
    std::vector<std::size_t> offsets;
    std::size_t point_size = 0;
    for (const auto& f : fields) {
        offsets.push_back(point_size);
        point_size += scalar_size(f.type) * static_cast<std::size_t>(f.count);
    }
    std::string out;
    out += "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
    for (const auto& f : fields) (out += ' ') += f.name;
    out += "\nSIZE";
    for (const auto& f : fields) (out += ' ') += std::to_string(scalar_size(f.type));
    out += "\nTYPE";
    for (const auto& f : fields) (out += ' ') += pcd_type_char(f.type);
    out += "\nCOUNT";
    for (const auto& f : fields) (out += ' ') += std::to_string(f.count);
    out +=
        "\nWIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) + "\nVIEWPOINT";
    for (float v : {origin.x(), origin.y(), origin.z(), q.w(), q.x(), q.y(), q.z()}) {
        out += ' ';
        io_detail::format_float(v, out);
    }
    out += "\nPOINTS " + std::to_string(n) + "\nDATA " + encoding_name(encoding) + "\n";

    switch (encoding) {
        case PcdEncoding::kAscii: {
            for (std::size_t i = 0; i < n; ++i) {
                bool first = true;
                for (std::size_t f = 0; f < fields.size(); ++f) {
                    const bool rgb_bits =
                        fields[f].type == ScalarType::kFloat32 && fields[f].name == "rgb";
                    for (int c = 0; c < fields[f].count; ++c) {
                        if (!first) out += ' ';
                        first = false;
                        const Scalar v = get(f, i, c);
                        if (rgb_bits)  // PCL's convention: the bit pattern as uint32
                            io_detail::format_scalar(Scalar{ScalarType::kUint32, v.bits}, out);
                        else
                            io_detail::format_scalar(v, out);
                    }
                }
                out += '\n';
            }
            break;
        }
        case PcdEncoding::kBinary: {
            // Point-major, written column by column straight into place.
            const std::size_t header = out.size();
            out.resize(header + n * point_size);
            char* data = out.data() + header;
            for (std::size_t f = 0; f < fields.size(); ++f) {
                const std::size_t sz = scalar_size(fields[f].type);
                for (int c = 0; c < fields[f].count; ++c)
                    column(f, c, data + offsets[f] + static_cast<std::size_t>(c) * sz, point_size);
            }
            break;
        }
        case PcdEncoding::kBinaryCompressed: {
            // Field-major: field f occupies n * its size bytes from n * offsets[f].
            std::string raw(n * point_size, '\0');
            for (std::size_t f = 0; f < fields.size(); ++f) {
                const std::size_t sz = scalar_size(fields[f].type);
                const std::size_t stride = sz * static_cast<std::size_t>(fields[f].count);
                for (int c = 0; c < fields[f].count; ++c)
                    column(f, c, raw.data() + n * offsets[f] + static_cast<std::size_t>(c) * sz,
                           stride);
            }
            if (raw.size() > std::numeric_limits<uint32_t>::max())
                throw InvalidArgument("write_pcd: cloud too large for binary_compressed (" +
                                      std::to_string(raw.size()) + " bytes)");
            // Compressed straight after the two size words; LZF's worst case grows the input
            // by 1 byte per 32, plus one.
            const std::size_t words = out.size();
            const std::size_t bound = std::min<std::size_t>(raw.size() + raw.size() / 16 + 64,
                                                            std::numeric_limits<uint32_t>::max());
            out.resize(words + 8 + bound);
            unsigned compressed = 0;
            if (!raw.empty()) {
                compressed = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()),
                                          out.data() + words + 8, static_cast<unsigned>(bound));
                if (compressed == 0) throw InvalidArgument("write_pcd: LZF compression failed");
            }
            const uint32_t sizes[2] = {compressed, static_cast<uint32_t>(raw.size())};
            std::memcpy(out.data() + words, sizes, 8);
            out.resize(words + 8 + compressed);
            break;
        }
    }
    return out;
}

}  // namespace

PcdHeader parse_pcd_header(std::string_view bytes, std::string_view name) {
    PcdHeader h;
    io_detail::LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string> names;
    std::vector<uint64_t> sizes;
    std::vector<char> types;
    std::vector<uint64_t> counts;
    std::optional<uint64_t> width;
    std::optional<uint64_t> height;
    std::optional<uint64_t> points;
    bool have_data = false;

    auto parse_u = [&](std::string_view tok, const char* what) {
        auto v = io_detail::parse_uint(tok);
        if (!v) fail(name, std::string("header: bad ") + what + " '" + excerpt(tok) + "'");
        return *v;
    };

    while (!have_data && lines.next(line)) {
        const std::string_view t = io_detail::trim(line);
        if (t.empty() || t.front() == '#') continue;
        const auto tok = io_detail::split_ws(t);
        const std::string key = io_detail::to_lower(tok[0]);
        const std::size_t nargs = tok.size() - 1;
        auto one = [&](const char* what) -> std::string_view {
            if (nargs != 1) fail(name, std::string("header: ") + what + " needs one value");
            return tok[1];
        };
        if (key == "version") {
            h.version = nargs >= 1 ? std::string(tok[1]) : std::string();
        } else if (key == "fields" || key == "columns") {
            names.clear();
            for (std::size_t k = 1; k < tok.size(); ++k) names.emplace_back(tok[k]);
        } else if (key == "size") {
            sizes.clear();
            for (std::size_t k = 1; k < tok.size(); ++k) sizes.push_back(parse_u(tok[k], "SIZE"));
        } else if (key == "type") {
            types.clear();
            for (std::size_t k = 1; k < tok.size(); ++k) {
                if (tok[k].size() != 1) fail(name, "header: bad TYPE '" + excerpt(tok[k]) + "'");
                types.push_back(
                    static_cast<char>(std::toupper(static_cast<unsigned char>(tok[k][0]))));
            }
        } else if (key == "count") {
            counts.clear();
            for (std::size_t k = 1; k < tok.size(); ++k) counts.push_back(parse_u(tok[k], "COUNT"));
        } else if (key == "width") {
            width = parse_u(one("WIDTH"), "WIDTH");
        } else if (key == "height") {
            height = parse_u(one("HEIGHT"), "HEIGHT");
        } else if (key == "points") {
            points = parse_u(one("POINTS"), "POINTS");
        } else if (key == "viewpoint") {
            if (nargs != 7) fail(name, "header: VIEWPOINT needs 7 values");
            float v[7];
            for (int k = 0; k < 7; ++k) {
                auto d = io_detail::parse_double(tok[static_cast<std::size_t>(k) + 1]);
                if (!d) fail(name, "header: bad VIEWPOINT value '" + excerpt(tok[k + 1]) + "'");
                v[k] = static_cast<float>(*d);
            }
            h.sensor_origin = Eigen::Vector3f(v[0], v[1], v[2]);
            h.sensor_orientation = Eigen::Quaternionf(v[3], v[4], v[5], v[6]);
        } else if (key == "data") {
            const std::string enc = io_detail::to_lower(one("DATA"));
            if (enc == "ascii")
                h.encoding = PcdEncoding::kAscii;
            else if (enc == "binary")
                h.encoding = PcdEncoding::kBinary;
            else if (enc == "binary_compressed")
                h.encoding = PcdEncoding::kBinaryCompressed;
            else
                fail(name, "header: unknown DATA encoding '" + excerpt(tok[1]) + "'");
            have_data = true;
        } else {
            fail(name, "header: unexpected line " + std::to_string(lines.line_number()) + " '" +
                           excerpt(t) + "'");
        }
    }
    if (!have_data) fail(name, "header: no DATA line (not a PCD file, or truncated header)");
    h.data_offset = lines.position();
    if (names.empty()) fail(name, "header: no FIELDS");
    const std::size_t nf = names.size();
    if (sizes.empty()) sizes.assign(nf, 4);
    if (types.empty()) types.assign(nf, 'F');
    if (counts.empty()) counts.assign(nf, 1);
    if (sizes.size() != nf || types.size() != nf || counts.size() != nf)
        fail(name, "header: " + std::to_string(nf) + " FIELDS but " + std::to_string(sizes.size()) +
                       " SIZE, " + std::to_string(types.size()) + " TYPE, " +
                       std::to_string(counts.size()) + " COUNT entries");
    for (std::size_t k = 0; k < nf; ++k) {
        const auto type = pcd_type(types[k], sizes[k]);
        if (!type)
            fail(name, "header: field '" + names[k] + "' has unsupported TYPE " + types[k] +
                           " SIZE " + std::to_string(sizes[k]));
        if (counts[k] < 1 || counts[k] > kMaxFieldCount)
            fail(name, "header: field '" + names[k] + "' has COUNT " + std::to_string(counts[k]));
        h.fields.push_back(FieldInfo{names[k], *type, static_cast<int>(counts[k])});
    }
    constexpr uint64_t kMax32 = std::numeric_limits<uint32_t>::max();
    if (!width && points) width = *points / std::max<uint64_t>(height.value_or(1), 1);
    if (!width) fail(name, "header: no WIDTH or POINTS");
    if (!height) height = 1;
    if (*width > kMax32 || *height > kMax32)
        fail(name, "header: WIDTH x HEIGHT " + std::to_string(*width) + " x " +
                       std::to_string(*height) + " too large");
    const uint64_t wh = *width * *height;
    if (!points) points = wh;
    if (*points != wh)
        fail(name, "header: POINTS " + std::to_string(*points) + " != WIDTH x HEIGHT " +
                       std::to_string(*width) + " x " + std::to_string(*height));
    h.width = static_cast<uint32_t>(*width);
    h.height = static_cast<uint32_t>(*height);
    h.points = static_cast<std::size_t>(*points);
    return h;
}

PointCloud read_pcd_from_memory(std::string_view bytes, std::string_view name) {
    const PcdHeader h = parse_pcd_header(bytes, name);
    check_body_size(h, bytes, name);
    std::vector<ExtraField> extras;
    const auto slots = slots_for(h.fields, extras);
    CloudAssembler assembler(h.points, slots, std::move(extras));
    if (h.encoding == PcdEncoding::kAscii) {
        decode_ascii(h, bytes, name, [&](std::size_t f, std::size_t i, int c, const Scalar& v) {
            assembler.set(slots[f], i, c, v);
        });
    } else {
        decode_columns(h, bytes, name,
                       [&](std::size_t f, int c, const char* base, std::size_t stride) {
                           assembler.set_column(slots[f], c, base, stride);
                       });
    }
    PointCloud cloud = assembler.take();
    cloud.width = h.width;
    cloud.height = h.height;
    cloud.sensor_origin = h.sensor_origin;
    cloud.sensor_orientation = h.sensor_orientation;
    return cloud;
}

PointCloud read_pcd(const std::filesystem::path& path) {
    const io_detail::FileBytes bytes = io_detail::read_file_bytes(path);
    return read_pcd_from_memory(bytes.view(), io_detail::display_name(path));
}

std::string write_pcd_to_memory(const PointCloud& cloud, PcdEncoding encoding) {
    cloud.validate();
    std::vector<FieldSlot> slots;
    auto add = [&](const char* n, ScalarType t, Role r) { slots.push_back({n, t, 1, r, -1, 0}); };
    add("x", ScalarType::kFloat32, Role::kX);
    add("y", ScalarType::kFloat32, Role::kY);
    add("z", ScalarType::kFloat32, Role::kZ);
    if (cloud.has_colors()) add("rgb", ScalarType::kFloat32, Role::kRgb);
    if (cloud.has_normals()) {
        add("normal_x", ScalarType::kFloat32, Role::kNx);
        add("normal_y", ScalarType::kFloat32, Role::kNy);
        add("normal_z", ScalarType::kFloat32, Role::kNz);
    }
    if (cloud.has_curvatures()) add("curvature", ScalarType::kFloat32, Role::kCurvature);
    if (cloud.has_intensities()) add("intensity", ScalarType::kFloat32, Role::kIntensity);
    if (cloud.has_labels()) add("label", ScalarType::kUint32, Role::kLabel);
    for (std::size_t e = 0; e < cloud.extra_fields.size(); ++e) {
        const auto& f = cloud.extra_fields[e];
        if (f.name.empty() || f.name.find_first_of(" \t\r\n") != std::string::npos)
            throw InvalidArgument("write_pcd: extra field name '" + f.name +
                                  "' is empty or contains whitespace");
        slots.push_back({f.name, f.type, f.count, Role::kExtra, static_cast<int>(e), 0});
    }
    // PCL 1.13 parses an ascii F field as a float's text, which cannot carry the rgb patterns that
    // are NaN (alpha 255, red >= 128); like PCL's own writer we declare ascii rgb as U4 (same
    // bits).
    if (cloud.has_colors() && encoding == PcdEncoding::kAscii) slots[3].type = ScalarType::kUint32;
    std::vector<OutField> fields;
    for (const auto& s : slots) fields.push_back({s.name, s.type, s.count});
    return encode(
        fields, cloud.size(), cloud.width, cloud.height, cloud.sensor_origin,
        cloud.sensor_orientation, encoding,
        [&](std::size_t f, std::size_t i, int c) {
            return io_detail::get_value(cloud, slots[f], i, c);
        },
        [&](std::size_t f, int c, char* base, std::size_t stride) {
            io_detail::get_column(cloud, slots[f], c, base, stride);
        });
}

void write_pcd(const std::filesystem::path& path, const PointCloud& cloud, PcdEncoding encoding) {
    write_file_atomically(path, write_pcd_to_memory(cloud, encoding));
}

const std::vector<DescriptorLayout>& descriptor_layouts() {
    // Field names and counts from PCL 1.13's POINT_CLOUD_REGISTER_POINT_STRUCT list
    // (pcl/impl/point_types.hpp); the third member of each entry is the name in the file.
    static const std::vector<DescriptorLayout> kLayouts = {
        {"fpfh", 33, "pcl::FPFHSignature33", {{"fpfh", 33, 0}}, false},
        {"pfh", 125, "pcl::PFHSignature125", {{"pfh", 125, 0}}, false},
        {"pfhrgb", 250, "pcl::PFHRGBSignature250", {{"pfhrgb", 250, 0}}, false},
        {"vfh", 308, "pcl::VFHSignature308", {{"vfh", 308, 0}}, false},
        {"shot", 352, "pcl::SHOT352", {{"shot", 352, 0}}, true},
        {"shot_color", 1344, "pcl::SHOT1344", {{"shot", 1344, 0}}, true},
        {"3dsc", 1980, "pcl::ShapeContext1980", {{"shape_context", 1980, 0}}, true},
        {"usc", 1960, "pcl::UniqueShapeContext1960", {{"shape_context", 1960, 0}}, true},
        {"esf", 640, "pcl::ESFSignature640", {{"esf", 640, 0}}, false},
        {"gfpfh", 16, "pcl::GFPFHSignature16", {{"gfpfh", 16, 0}}, false},
        {"grsd", 21, "pcl::GRSDSignature21", {{"grsd", 21, 0}}, false},
        {"rsd", 2, "pcl::PrincipalRadiiRSD", {{"r_min", 1, 0}, {"r_max", 1, 1}}, false},
        {"narf", 36, "pcl::Narf36", {{"descriptor", 36, 0}}, false},
        {"crh", 90, "pcl::Histogram<90>", {{"histogram", 90, 0}}, false},
        {"spin_image", 153, "pcl::Histogram<153>", {{"histogram", 153, 0}}, false},
        {"rift", 32, "pcl::Histogram<32>", {{"histogram", 32, 0}}, false},
        // RoPS with PCL's default 3 rotations. Files of the earlier `rops[135]` layout still read
        // as `rops` (no layout matches them: the largest field gives the name).
        {"rops", 135, "pcl::Histogram<135>", {{"histogram", 135, 0}}, false},
        {"intensity_gradient",
         3,
         "pcl::IntensityGradient",
         {{"gradient_x", 1, 0}, {"gradient_y", 1, 1}, {"gradient_z", 1, 2}},
         false},
        {"histogram", 0, "pcl::Histogram<N>", {{"histogram", 0, 0}}, false},
    };
    return kLayouts;
}

const DescriptorLayout* find_descriptor_layout(std::string_view name) {
    for (const auto& l : descriptor_layouts())
        if (name == l.name) return &l;
    return nullptr;
}

namespace {

constexpr const char* kFrameField = "rf";

// Index of the non-padding field called `name` with `count` values (any count when 0), or npos.
std::size_t find_field(const PcdHeader& h, std::string_view name, int count) {
    for (std::size_t f = 0; f < h.fields.size(); ++f)
        if (h.fields[f].name == name && (count == 0 || h.fields[f].count == count)) return f;
    return std::string::npos;
}

}  // namespace

Descriptors read_pcd_descriptors_from_memory(std::string_view bytes, std::string_view name) {
    const PcdHeader h = parse_pcd_header(bytes, name);
    // Where each file field goes: column `first` of the row (or of the frame), or nowhere.
    struct Target {
        bool used = false;
        bool frame = false;
        int first = 0;
    };
    std::vector<Target> targets(h.fields.size());
    std::string result_name;
    int dim = 0;
    for (const auto& layout : descriptor_layouts()) {
        std::vector<std::size_t> found;
        for (const auto& lf : layout.fields) {
            const std::size_t f = find_field(h, lf.name, lf.count);
            if (f == std::string::npos) break;
            found.push_back(f);
        }
        if (found.size() != layout.fields.size()) continue;
        result_name = layout.name;
        for (std::size_t k = 0; k < found.size(); ++k) {
            targets[found[k]] = {true, false, layout.fields[k].first};
            dim = std::max(dim, layout.fields[k].first + h.fields[found[k]].count);
        }
        break;
    }
    if (result_name.empty()) {
        // A frame field `rf[9]` is the descriptor only when nothing else is there.
        const std::size_t frame = find_field(h, kFrameField, Descriptors::kFrameValues);
        std::size_t chosen = h.fields.size();
        for (std::size_t f = 0; f < h.fields.size(); ++f) {
            if (h.fields[f].name == "_" || f == frame) continue;
            if (chosen == h.fields.size() || h.fields[f].count > h.fields[chosen].count) chosen = f;
        }
        if (chosen == h.fields.size()) chosen = frame;
        if (chosen == std::string::npos) fail(name, "no descriptor field (only padding)");
        result_name = h.fields[chosen].name;
        dim = h.fields[chosen].count;
        targets[chosen] = {true, false, 0};
    }
    const std::size_t rf = find_field(h, kFrameField, Descriptors::kFrameValues);
    const bool with_frames = rf != std::string::npos && !targets[rf].used;
    if (with_frames) targets[rf] = {true, true, 0};
    check_body_size(h, bytes, name);
    Descriptors d(result_name, dim, h.points);
    constexpr auto kFrame = static_cast<std::size_t>(Descriptors::kFrameValues);
    if (with_frames) d.frames.assign(h.points * kFrame, 0.0f);
    const auto udim = static_cast<std::size_t>(dim);
    // Column c of field f for point i lands at out(f)[i * stride(f) + c].
    auto out = [&](std::size_t f) {
        return (targets[f].frame ? d.frames.data() : d.data.data()) +
               static_cast<std::size_t>(targets[f].first);
    };
    auto stride = [&](std::size_t f) { return targets[f].frame ? kFrame : udim; };
    if (h.encoding == PcdEncoding::kAscii) {
        decode_ascii(h, bytes, name, [&](std::size_t f, std::size_t i, int c, const Scalar& v) {
            if (targets[f].used) out(f)[i * stride(f) + static_cast<std::size_t>(c)] = v.as_float();
        });
    } else {
        decode_columns(
            h, bytes, name, [&](std::size_t f, int c, const char* base, std::size_t step) {
                if (!targets[f].used) return;
                float* o = out(f) + static_cast<std::size_t>(c);
                const std::size_t s = stride(f);
                const ScalarType type = h.fields[f].type;
                for (std::size_t i = 0; i < h.points; ++i)
                    o[i * s] = io_detail::load_scalar(type, base + i * step, false).as_float();
            });
    }
    return d;
}

std::string write_pcd_descriptors_to_memory(const Descriptors& d, PcdEncoding encoding) {
    if (d.name.empty() || d.name.find_first_of(" \t\r\n") != std::string::npos)
        throw InvalidArgument("write_descriptors: name '" + d.name +
                              "' is empty or contains whitespace");
    if (d.dim < 1)
        throw InvalidArgument("write_descriptors: dim " + std::to_string(d.dim) + " < 1");
    if (d.data.size() % static_cast<std::size_t>(d.dim) != 0)
        throw InvalidArgument("write_descriptors: " + std::to_string(d.data.size()) +
                              " values are not a multiple of dim " + std::to_string(d.dim));
    const std::size_t n = d.rows();
    if (n > std::numeric_limits<uint32_t>::max())
        throw InvalidArgument("write_descriptors: too many rows (" + std::to_string(n) + ")");
    if (!d.frames.empty() && !d.has_frames())
        throw InvalidArgument("write_descriptors: " + std::to_string(d.frames.size()) +
                              " frame values for " + std::to_string(n) + " rows (need " +
                              std::to_string(Descriptors::kFrameValues) + " per row)");
    const DescriptorLayout* layout = find_descriptor_layout(d.name);
    if (layout != nullptr && layout->dim != 0 && d.dim != layout->dim)
        throw InvalidArgument("write_descriptors: '" + d.name + "' must have dim " +
                              std::to_string(layout->dim) + ", got " + std::to_string(d.dim));
    if (layout != nullptr && !layout->frame && !d.frames.empty())
        throw InvalidArgument("write_descriptors: '" + d.name + "' (" + layout->pcl_type +
                              ") has no reference frame field, but frames were given");

    // (file field, first column, is frame)
    struct Source {
        int first;
        bool frame;
    };
    std::vector<OutField> fields;
    std::vector<Source> sources;
    if (layout != nullptr) {
        for (const auto& f : layout->fields) {
            fields.push_back({f.name, ScalarType::kFloat32, f.count == 0 ? d.dim : f.count});
            sources.push_back({f.first, false});
        }
    } else {
        fields.push_back({d.name, ScalarType::kFloat32, d.dim});
        sources.push_back({0, false});
    }
    if ((layout != nullptr && layout->frame) || (layout == nullptr && !d.frames.empty())) {
        fields.push_back({kFrameField, ScalarType::kFloat32, Descriptors::kFrameValues});
        sources.push_back({0, true});
    }
    const auto dim = static_cast<std::size_t>(d.dim);
    constexpr auto kFrame = static_cast<std::size_t>(Descriptors::kFrameValues);
    // Frames absent: `rf` is written as zeros.
    auto value = [&](std::size_t f, std::size_t i, int c) {
        const auto col = static_cast<std::size_t>(sources[f].first + c);
        if (sources[f].frame) return d.frames.empty() ? 0.0f : d.frames[i * kFrame + col];
        return d.data[i * dim + col];
    };
    return encode(
        fields, n, static_cast<uint32_t>(n), 1, Eigen::Vector3f::Zero(),
        Eigen::Quaternionf::Identity(), encoding,
        [&](std::size_t f, std::size_t i, int c) {
            return Scalar::from_float(ScalarType::kFloat32, value(f, i, c));
        },
        [&](std::size_t f, int c, char* base, std::size_t step) {
            for (std::size_t i = 0; i < n; ++i) {
                const float v = value(f, i, c);
                std::memcpy(base + i * step, &v, sizeof v);
            }
        });
}

}  // namespace pointkit
