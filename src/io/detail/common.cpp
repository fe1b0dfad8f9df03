// SPDX-License-Identifier: BSD-3-Clause
#include "io/detail/common.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <system_error>
#include <type_traits>
#include <vector>

namespace pointkit::io_detail {

namespace {

template <typename T>
T bits_as(uint64_t bits) {
    T v;
    std::memcpy(&v, &bits, sizeof(T));
    return v;
}

template <typename T>
uint64_t as_bits(T v) {
    uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof(T));
    return bits;
}

// Saturating, NaN-safe conversion of a double to integer type T (rounds toward zero).
template <typename T>
T saturate(double v) {
    if (std::isnan(v)) return T{0};
    constexpr auto lo = static_cast<double>(std::numeric_limits<T>::lowest());
    constexpr auto hi = static_cast<double>(std::numeric_limits<T>::max());
    if (v <= lo) return std::numeric_limits<T>::lowest();
    if (v >= hi) return std::numeric_limits<T>::max();
    return static_cast<T>(v);
}

bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

// from_chars for floating point, accepting a leading '+' and case-insensitive nan/inf.
template <typename T>
std::optional<T> parse_float(std::string_view token) {
    if (token.empty()) return std::nullopt;
    bool negative = false;
    std::string_view body = token;
    if (body.front() == '+' || body.front() == '-') {
        negative = body.front() == '-';
        body.remove_prefix(1);
    }
    if (body.empty()) return std::nullopt;
    const std::string lower = to_lower(body);
    if (lower == "nan" || lower.starts_with("nan(") || lower == "-nan") {
        const T v = std::numeric_limits<T>::quiet_NaN();
        return negative ? -v : v;
    }
    if (lower == "inf" || lower == "infinity") {
        const T v = std::numeric_limits<T>::infinity();
        return negative ? -v : v;
    }
    T v{};
    const auto* first = body.data();
    const auto* last = body.data() + body.size();
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (ptr != last) return std::nullopt;
    if (ec == std::errc::result_out_of_range) {
        // Overflow or underflow: strtod semantics (inf or a denormal/zero) are what users expect.
        const std::string copy(body);
        if constexpr (std::is_same_v<T, float>)
            v = std::strtof(copy.c_str(), nullptr);
        else
            v = std::strtod(copy.c_str(), nullptr);
    } else if (ec != std::errc{}) {
        return std::nullopt;
    }
    return negative ? -v : v;
}

template <typename T>
std::optional<T> parse_int(std::string_view token) {
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    T v{};
    const auto* last = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), last, v);
    if (ec == std::errc{} && ptr == last) return v;
    // Not a plain integer (e.g. "1.0", "nan", out of range): convert through double.
    const auto d = parse_float<double>(token);
    if (!d) return std::nullopt;
    return saturate<T>(*d);
}

template <typename T>
void append_chars(T v, std::string& out) {
    char buf[64];
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
    out.append(buf, ec == std::errc{} ? ptr : buf);
}

}  // namespace

double Scalar::as_double() const {
    switch (type) {
        case ScalarType::kInt8:
            return bits_as<int8_t>(bits);
        case ScalarType::kUint8:
            return bits_as<uint8_t>(bits);
        case ScalarType::kInt16:
            return bits_as<int16_t>(bits);
        case ScalarType::kUint16:
            return bits_as<uint16_t>(bits);
        case ScalarType::kInt32:
            return bits_as<int32_t>(bits);
        case ScalarType::kUint32:
            return bits_as<uint32_t>(bits);
        case ScalarType::kInt64:
            return static_cast<double>(bits_as<int64_t>(bits));
        case ScalarType::kUint64:
            return static_cast<double>(bits_as<uint64_t>(bits));
        case ScalarType::kFloat32:
            return bits_as<float>(bits);
        case ScalarType::kFloat64:
            return bits_as<double>(bits);
    }
    return 0.0;
}

float Scalar::as_float() const {
    if (type == ScalarType::kFloat32) return bits_as<float>(bits);
    return static_cast<float>(as_double());
}

uint32_t Scalar::as_u32_bits() const {
    switch (type) {
        case ScalarType::kInt32:
        case ScalarType::kUint32:
        case ScalarType::kFloat32:
            return static_cast<uint32_t>(bits & 0xffffffffu);
        default:
            return as_u32_value();
    }
}

uint32_t Scalar::as_u32_value() const {
    if (type == ScalarType::kUint32) return static_cast<uint32_t>(bits);
    return saturate<uint32_t>(as_double());
}

Scalar Scalar::from_double(ScalarType type, double v) {
    Scalar s{type, 0};
    switch (type) {
        case ScalarType::kInt8:
            s.bits = as_bits(saturate<int8_t>(v));
            break;
        case ScalarType::kUint8:
            s.bits = as_bits(saturate<uint8_t>(v));
            break;
        case ScalarType::kInt16:
            s.bits = as_bits(saturate<int16_t>(v));
            break;
        case ScalarType::kUint16:
            s.bits = as_bits(saturate<uint16_t>(v));
            break;
        case ScalarType::kInt32:
            s.bits = as_bits(saturate<int32_t>(v));
            break;
        case ScalarType::kUint32:
            s.bits = as_bits(saturate<uint32_t>(v));
            break;
        case ScalarType::kInt64:
            s.bits = as_bits(saturate<int64_t>(v));
            break;
        case ScalarType::kUint64:
            s.bits = as_bits(saturate<uint64_t>(v));
            break;
        case ScalarType::kFloat32:
            s.bits = as_bits(static_cast<float>(v));
            break;
        case ScalarType::kFloat64:
            s.bits = as_bits(v);
            break;
    }
    // Negative integers were stored sign-extended into 64 bits; keep only the value's bytes.
    const std::size_t n = scalar_size(type);
    if (n < 8) s.bits &= (uint64_t{1} << (8 * n)) - 1;
    return s;
}

Scalar Scalar::from_float(ScalarType type, float v) {
    if (type == ScalarType::kFloat32) return Scalar{type, as_bits(v)};
    return from_double(type, static_cast<double>(v));
}

Scalar Scalar::from_u32(ScalarType type, uint32_t v) {
    switch (type) {
        case ScalarType::kInt32:
        case ScalarType::kUint32:
        case ScalarType::kFloat32:
            return Scalar{type, v};
        default:
            return from_double(type, static_cast<double>(v));
    }
}

std::optional<Scalar> parse_scalar(ScalarType type, std::string_view token) {
    auto make = [type](auto v) -> std::optional<Scalar> {
        Scalar s{type, as_bits(v)};
        return s;
    };
    switch (type) {
        case ScalarType::kInt8:
            if (auto v = parse_int<int8_t>(token)) return Scalar{type, static_cast<uint8_t>(*v)};
            return std::nullopt;
        case ScalarType::kUint8:
            if (auto v = parse_int<uint8_t>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kInt16:
            if (auto v = parse_int<int16_t>(token)) return Scalar{type, static_cast<uint16_t>(*v)};
            return std::nullopt;
        case ScalarType::kUint16:
            if (auto v = parse_int<uint16_t>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kInt32:
            if (auto v = parse_int<int32_t>(token)) return Scalar{type, static_cast<uint32_t>(*v)};
            return std::nullopt;
        case ScalarType::kUint32:
            if (auto v = parse_int<uint32_t>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kInt64:
            if (auto v = parse_int<int64_t>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kUint64:
            if (auto v = parse_int<uint64_t>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kFloat32:
            if (auto v = parse_float<float>(token)) return make(*v);
            return std::nullopt;
        case ScalarType::kFloat64:
            if (auto v = parse_float<double>(token)) return make(*v);
            return std::nullopt;
    }
    return std::nullopt;
}

std::optional<double> parse_double(std::string_view token) { return parse_float<double>(token); }

std::optional<uint64_t> parse_uint(std::string_view token) {
    uint64_t v = 0;
    const auto* last = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), last, v);
    if (token.empty() || ec != std::errc{} || ptr != last) return std::nullopt;
    return v;
}

void format_float(float v, std::string& out) {
    if (std::isnan(v)) {
        out += "nan";
    } else if (std::isinf(v)) {
        out += v < 0 ? "-inf" : "inf";
    } else {
        append_chars(v, out);
    }
}

void format_double(double v, std::string& out) {
    if (std::isnan(v)) {
        out += "nan";
    } else if (std::isinf(v)) {
        out += v < 0 ? "-inf" : "inf";
    } else {
        append_chars(v, out);
    }
}

void format_scalar(const Scalar& s, std::string& out) {
    switch (s.type) {
        case ScalarType::kInt8:
            append_chars(bits_as<int8_t>(s.bits), out);
            break;
        case ScalarType::kUint8:
            append_chars(bits_as<uint8_t>(s.bits), out);
            break;
        case ScalarType::kInt16:
            append_chars(bits_as<int16_t>(s.bits), out);
            break;
        case ScalarType::kUint16:
            append_chars(bits_as<uint16_t>(s.bits), out);
            break;
        case ScalarType::kInt32:
            append_chars(bits_as<int32_t>(s.bits), out);
            break;
        case ScalarType::kUint32:
            append_chars(bits_as<uint32_t>(s.bits), out);
            break;
        case ScalarType::kInt64:
            append_chars(bits_as<int64_t>(s.bits), out);
            break;
        case ScalarType::kUint64:
            append_chars(bits_as<uint64_t>(s.bits), out);
            break;
        case ScalarType::kFloat32:
            format_float(bits_as<float>(s.bits), out);
            break;
        case ScalarType::kFloat64:
            format_double(bits_as<double>(s.bits), out);
            break;
    }
}

std::string_view Tokenizer::next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
        if (text_[pos_] == '\n') ++line_;
        ++pos_;
    }
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
}

std::string_view Tokenizer::rest_of_line() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    std::string_view rest = text_.substr(start, pos_ - start);
    if (pos_ < text_.size()) {
        ++pos_;
        ++line_;
    }
    return trim(rest);
}

bool Tokenizer::at_end() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
        if (text_[pos_] == '\n') ++line_;
        ++pos_;
    }
    return pos_ >= text_.size();
}

bool LineReader::next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++line_;
    return true;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

std::vector<std::string_view> split_ws(std::string_view s) {
    std::vector<std::string_view> out;
    Tokenizer t(s);
    for (auto tok = t.next(); !tok.empty(); tok = t.next()) out.push_back(tok);
    return out;
}

std::string to_lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

namespace {
// Opens `path` for reading and returns its size; the errors of read_file.
std::size_t open_for_reading(const std::filesystem::path& path, std::ifstream& in) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw IoError(path.string() + ": is a directory, not a file");
    in.open(path, std::ios::binary);
    if (!in) {
        if (!std::filesystem::exists(path, ec)) throw IoError(path.string() + ": no such file");
        throw IoError(path.string() + ": cannot open for reading");
    }
    in.seekg(0, std::ios::end);
    const auto size = in.tellg();
    if (size < 0) throw IoError(path.string() + ": cannot determine file size");
    in.seekg(0, std::ios::beg);
    return static_cast<std::size_t>(size);
}

void read_into(const std::filesystem::path& path, std::ifstream& in, char* data, std::size_t size) {
    if (size > 0 && !in.read(data, static_cast<std::streamsize>(size)))
        throw IoError(path.string() + ": read failed");
}
}  // namespace

std::string read_file(const std::filesystem::path& path) {
    std::ifstream in;
    const std::size_t size = open_for_reading(path, in);
    std::string data(size, '\0');
    read_into(path, in, data.data(), size);
    return data;
}

FileBytes read_file_bytes(const std::filesystem::path& path) {
    std::ifstream in;
    FileBytes bytes;
    bytes.size = open_for_reading(path, in);
    bytes.data.reset(new char[bytes.size]);
    read_into(path, in, bytes.data.get(), bytes.size);
    return bytes;
}

std::string display_name(const std::filesystem::path& path) { return path.filename().string(); }

void fail(std::string_view name, const std::string& what) {
    throw ParseError(std::string(name) + ": " + what);
}

std::string extension_of(const std::filesystem::path& path) {
    std::string ext = to_lower(path.extension().string());
    if (!ext.empty() && ext.front() == '.') ext.erase(0, 1);
    return ext;
}

}  // namespace pointkit::io_detail
