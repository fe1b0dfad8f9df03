// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/viz/histogram_plot.hpp"
#include "pointkit/viz/png.hpp"

namespace pk = pointkit;

namespace {

uint32_t be32(const std::string& s, std::size_t at) {
    return (static_cast<uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
           (static_cast<uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
           (static_cast<uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
           static_cast<uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

/// Bitwise CRC-32 (independent of the encoder's table).
uint32_t crc(const std::string& s) {
    uint32_t c = 0xffffffffu;
    for (const char ch : s) {
        c ^= static_cast<unsigned char>(ch);
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

/// Decodes what encode_png writes: checks every chunk CRC, the zlib stream (stored blocks,
/// Adler-32) and returns the palette indices.
std::vector<uint8_t> decode(const std::string& png, int& w, int& h, std::size_t& colours) {
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    std::string idat;
    std::size_t pos = 8;
    while (pos < png.size()) {
        const uint32_t len = be32(png, pos);
        const std::string type = png.substr(pos + 4, 4);
        const std::string data = png.substr(pos + 8, len);
        EXPECT_EQ(be32(png, pos + 8 + len), crc(type + data)) << type;
        if (type == "IHDR") {
            w = static_cast<int>(be32(data, 0));
            h = static_cast<int>(be32(data, 4));
            EXPECT_EQ(data[8], 8);
            EXPECT_EQ(data[9], 3);
        } else if (type == "PLTE") {
            colours = data.size() / 3;
        } else if (type == "IDAT") {
            idat += data;
        }
        pos += 12 + len;
    }
    EXPECT_EQ(pos, png.size());
    std::string raw;
    std::size_t p = 2;  // zlib header
    EXPECT_EQ(
        (static_cast<unsigned char>(idat[0]) * 256 + static_cast<unsigned char>(idat[1])) % 31, 0);
    for (bool last = false; !last;) {
        last = (idat[p] & 1) != 0;
        const std::size_t len =
            static_cast<unsigned char>(idat[p + 1]) |
            (static_cast<std::size_t>(static_cast<unsigned char>(idat[p + 2])) << 8);
        const std::size_t nlen =
            static_cast<unsigned char>(idat[p + 3]) |
            (static_cast<std::size_t>(static_cast<unsigned char>(idat[p + 4])) << 8);
        EXPECT_EQ(len ^ 0xffffu, nlen);
        raw += idat.substr(p + 5, len);
        p += 5 + len;
    }
    uint32_t a = 1, b = 0;
    for (const char ch : raw) {
        a = (a + static_cast<unsigned char>(ch)) % 65521u;
        b = (b + a) % 65521u;
    }
    EXPECT_EQ(be32(idat, p), (b << 16) | a);
    std::vector<uint8_t> px;
    for (int y = 0; y < h; ++y) {
        const std::size_t row = static_cast<std::size_t>(y) * (static_cast<std::size_t>(w) + 1);
        EXPECT_EQ(raw[row], 0);
        for (int x = 0; x < w; ++x)
            px.push_back(static_cast<uint8_t>(raw[row + 1 + static_cast<std::size_t>(x)]));
    }
    return px;
}

pk::Descriptors ramp(int rows, int dim) {
    pk::Descriptors d("fpfh_like", dim, static_cast<std::size_t>(rows));
    for (int r = 0; r < rows; ++r)
        for (int b = 0; b < dim; ++b)
            d.row(static_cast<std::size_t>(r))[static_cast<std::size_t>(b)] =
                static_cast<float>((b + r) % dim);
    return d;
}

TEST(Png, RoundTripsThroughAnIndependentDecoder) {
    pk::IndexedImage im;
    im.width = 300;
    im.height = 250;  // > 65535 bytes: several stored blocks
    im.palette = {{255, 255, 255}, {10, 20, 30}, {200, 0, 0}};
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) im.pixels.push_back(static_cast<uint8_t>((x * y) % 3));
    const std::string png = pk::encode_png(im);
    int w = 0, h = 0;
    std::size_t colours = 0;
    EXPECT_EQ(decode(png, w, h, colours), im.pixels);
    EXPECT_EQ(w, 300);
    EXPECT_EQ(h, 250);
    EXPECT_EQ(colours, 3u);
    pk::IndexedImage bad = im;
    bad.pixels[5] = 7;
    EXPECT_THROW((void)pk::encode_png(bad), pk::InvalidArgument);
    EXPECT_THROW((void)pk::encode_png(pk::IndexedImage{}), pk::InvalidArgument);
}

TEST(HistogramPlot, DrawsEveryValidRowAndTheChosenOne) {
    pk::Descriptors d = ramp(3, 33);
    d.set_invalid(1);
    const auto all = pk::plot_histogram_image(d, {.width = 400, .height = 200});
    ASSERT_EQ(all.pixels.size(), 400u * 200u);
    std::vector<int> count(all.palette.size(), 0);
    for (const uint8_t p : all.pixels) ++count[p];
    EXPECT_GT(count[1], 0);  // axes
    EXPECT_GT(count[3], 0);  // row 0: first line colour
    EXPECT_GT(count[4], 0);  // row 2 (row 1 is NaN): second colour
    EXPECT_EQ(count[5], 0);
    const auto one = pk::plot_histogram_image(d, {.width = 400, .height = 200, .row = 2});
    std::vector<int> c1(one.palette.size(), 0);
    for (const uint8_t p : one.pixels) ++c1[p];
    EXPECT_GT(c1[3], 400);  // bars fill area
    int w = 0, h = 0;
    std::size_t colours = 0;
    EXPECT_EQ(decode(pk::plot_histogram_png(d, {.width = 400, .height = 200}), w, h, colours),
              all.pixels);
    const std::string svg = pk::plot_histogram_svg(d);
    EXPECT_EQ(svg.rfind("<svg", 0), 0u);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_NE(svg.find("fpfh_like (33 bins, 2 rows)"), std::string::npos);
    EXPECT_NE(svg.find("<polyline"), std::string::npos);
    EXPECT_NE(pk::plot_histogram_svg(d, {.row = 0}).find("<rect x="), std::string::npos);
    EXPECT_THROW((void)pk::plot_histogram_image(d, {.row = 3}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::plot_histogram_image(d, {.width = 10}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::plot_histogram_image(pk::Descriptors{}), pk::InvalidArgument);
}

}  // namespace
