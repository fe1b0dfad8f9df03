// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared helpers of the io readers and writers: typed scalars as raw bits, text tokenising and
// number formatting that round-trips exactly, byte order, file reading, error messages.

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::io_detail {

static_assert(std::endian::native == std::endian::little,
              "pointkit io assumes a little-endian host");

/// A value of a ScalarType held as its raw bits (low scalar_size(type) bytes), so that float bit
/// patterns (NaN payloads, PCL's packed rgb) survive untouched.
struct Scalar {
    ScalarType type = ScalarType::kFloat32;
    uint64_t bits = 0;

    [[nodiscard]] double as_double() const;
    /// Exact bits for kFloat32, a conversion otherwise.
    [[nodiscard]] float as_float() const;
    /// The low 32 bits for 32-bit types (a float's bit pattern), a saturating conversion otherwise.
    [[nodiscard]] uint32_t as_u32_bits() const;
    /// Saturating conversion to uint32 of the value (not the bits); NaN gives 0.
    [[nodiscard]] uint32_t as_u32_value() const;

    [[nodiscard]] static Scalar from_double(ScalarType type, double v);
    [[nodiscard]] static Scalar from_float(ScalarType type, float v);
    [[nodiscard]] static Scalar from_u32(ScalarType type, uint32_t v);
};

/// Reads a scalar from `size` = scalar_size(type) bytes at `p`, swapping when `big_endian`.
[[nodiscard]] inline Scalar load_scalar(ScalarType type, const char* p, bool big_endian) {
    Scalar s{type, 0};
    const std::size_t n = scalar_size(type);
    unsigned char b[8] = {};
    std::memcpy(b, p, n);
    if (big_endian) {
        for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    }
    std::memcpy(&s.bits, b, n);
    return s;
}

/// Appends the scalar's bytes to `out` (little or big endian).
inline void store_scalar(const Scalar& s, bool big_endian, std::string& out) {
    const std::size_t n = scalar_size(s.type);
    unsigned char b[8];
    std::memcpy(b, &s.bits, 8);
    if (big_endian) {
        for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    }
    out.append(reinterpret_cast<const char*>(b), n);
}

/// Parses one text token as a value of `type`. Floats accept `nan`, `inf` (any case, optional
/// sign); integer types also accept a decimal number (rounded toward zero, saturated; NaN → 0).
/// Returns nullopt when the token is not a number.
[[nodiscard]] std::optional<Scalar> parse_scalar(ScalarType type, std::string_view token);

/// Parses a token as double (same rules as parse_scalar).
[[nodiscard]] std::optional<double> parse_double(std::string_view token);

/// Parses a non-negative integer token (no sign, no fraction).
[[nodiscard]] std::optional<uint64_t> parse_uint(std::string_view token);

/// Appends the shortest text that parses back to the same value (`nan`, `inf`, `-inf`).
void format_scalar(const Scalar& s, std::string& out);
void format_float(float v, std::string& out);
void format_double(double v, std::string& out);

/// Splits text into whitespace-separated tokens, tracking line numbers.
class Tokenizer {
  public:
    explicit Tokenizer(std::string_view text) : text_(text) {}
    /// Next token, or empty at end of input.
    std::string_view next();
    /// The rest of the current line (after the last token returned), trimmed, and moves past it.
    std::string_view rest_of_line();
    [[nodiscard]] bool at_end();
    [[nodiscard]] std::size_t line() const { return line_; }
    [[nodiscard]] std::size_t position() const { return pos_; }

  private:
    std::string_view text_;
    std::size_t pos_ = 0;
    std::size_t line_ = 1;
};

/// Splits `text` into lines (without the terminator, `\r` removed), one at a time.
class LineReader {
  public:
    explicit LineReader(std::string_view text, std::size_t start = 0) : text_(text), pos_(start) {}
    /// False at end of input.
    bool next(std::string_view& line);
    [[nodiscard]] std::size_t position() const { return pos_; }
    [[nodiscard]] std::size_t line_number() const { return line_; }

  private:
    std::string_view text_;
    std::size_t pos_ = 0;
    std::size_t line_ = 0;
};

/// A colour channel from a number already scaled to 0-255: rounded, clamped, NaN gives 0.
[[nodiscard]] inline uint8_t to_channel(double v) {
    v = std::round(v);
    if (!(v > 0.0)) return 0;  // also NaN
    if (v >= 255.0) return 255;
    return static_cast<uint8_t>(v);
}

/// Whitespace-trimmed view.
[[nodiscard]] std::string_view trim(std::string_view s);

/// Splits on whitespace.
[[nodiscard]] std::vector<std::string_view> split_ws(std::string_view s);

/// Lower-case copy.
[[nodiscard]] std::string to_lower(std::string_view s);

/// Whole file into memory; IoError when it cannot be opened or read.
[[nodiscard]] std::string read_file(const std::filesystem::path& path);

/// A file's bytes in a buffer that was not zero-filled first.
struct FileBytes {
    std::unique_ptr<char[]> data;
    std::size_t size = 0;
    [[nodiscard]] std::string_view view() const { return {data.get(), size}; }
};

/// As read_file (same errors), without initialising the buffer before the read: large binary
/// files are then written to memory once instead of twice.
[[nodiscard]] FileBytes read_file_bytes(const std::filesystem::path& path);

/// The name used in error messages for a file.
[[nodiscard]] std::string display_name(const std::filesystem::path& path);

/// Throws ParseError("<name>: <what>").
[[noreturn]] void fail(std::string_view name, const std::string& what);

/// Lower-case extension without the dot.
[[nodiscard]] std::string extension_of(const std::filesystem::path& path);

}  // namespace pointkit::io_detail
