// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Histogram plots of descriptors as PNG or SVG, without a window (what PCL's
/// PCLHistogramVisualizer / PCLPlotter show on screen).

#include <string>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/viz/png.hpp"

namespace pointkit {

/// Parameters of the histogram plots.
struct HistogramPlotParams {
    int width = 800;   ///< image width [pixels], >= 64
    int height = 400;  ///< image height [pixels], >= 64
    /// Plot only this row (drawn as bars); -1 = every row, one coloured line each.
    long long row = -1;
    std::string title = {};  ///< SVG title (default: descriptor name, dimension, rows)
};

/// The plot as a palette image: bins along x, values along y from 0 to the largest plotted
/// value (1 when all are 0), axes and a light grid. NaN (invalid) rows are not drawn.
/// @throws InvalidArgument for a descriptor of dim < 1, a size below 64 pixels, or a row index
///         out of range.
[[nodiscard]] IndexedImage plot_histogram_image(const Descriptors& d,
                                                const HistogramPlotParams& params = {});

/// The same plot as PNG bytes (encode_png of plot_histogram_image).
[[nodiscard]] std::string plot_histogram_png(const Descriptors& d,
                                             const HistogramPlotParams& params = {});

/// The plot as an SVG document (title, axis labels and ticks included).
/// @throws InvalidArgument as plot_histogram_image.
[[nodiscard]] std::string plot_histogram_svg(const Descriptors& d,
                                             const HistogramPlotParams& params = {});

}  // namespace pointkit
