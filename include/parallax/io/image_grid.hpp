// parallax/io/image_grid.hpp: several images in a grid with captions, upscaled so 64x64 pixels are visible.
//
// Each image is enlarged by an integer factor with nearest neighbour (a prediction's pixels stay
// pixels), laid out row by row under an optional title, each with a caption below it. Written as
// PNG (DejaVu Sans captions, io/detail/font.hpp) or SVG (the images embedded as PNG, drawn
// pixelated, captions as text). Grey and RGBA images are shown as RGB. Writes are atomic.
//   parallax::io::ImageGrid g{.title = "epoch 3", .columns = 3, .scale = 4};
//   g.add(left, "input (left)"); g.add(right, "target (right)"); g.add(pred, "prediction");
//   g.write_png("samples/epoch_003.png"); g.write_svg("samples/epoch_003.svg");
#pragma once

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/figure.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/png.hpp"

#include <algorithm>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::io {

struct ImageGrid {
    std::string title{};
    std::size_t columns = 3;
    std::size_t scale = 4;  // each image pixel becomes scale x scale pixels
    std::filesystem::path font = detail::default_font;
    struct Cell {
        Image8 image{};  // RGB
        std::string caption{};
    };
    std::vector<Cell> cells{};

    // Takes 1 to 4 channels (grey replicated, alpha dropped); an empty caption leaves its line blank.
    ImageGrid& add(const Image8& img, std::string caption = {})
    {
        Image8 rgb{img.width, img.height, 3, std::vector<std::uint8_t>(img.width * img.height * 3)};
        if (img.channels >= 1 && img.channels <= 4 && img.pixels.size() == img.width * img.height * img.channels)
            for (std::size_t i = 0; i < img.width * img.height; ++i)
                detail::convert_pixel<std::uint8_t>(&img.pixels[i * img.channels], img.channels, &rgb.pixels[i * 3], 3, 255);
        else rgb.channels = img.channels, rgb.pixels.clear();  // reported with the file name when written
        cells.push_back({std::move(rgb), std::move(caption)});
        return *this;
    }

    std::string svg(std::string_view name = "image grid") const;
    Image8 render(std::string_view name = "image grid") const;
    void write_svg(const std::filesystem::path& path) const { write_file_atomic(path, svg(path.string())); }
    void write_png(const std::filesystem::path& path) const { io::write_png(path, render(path.string())); }
};

namespace detail {

inline Drawing layout_grid(const ImageGrid& g, std::string_view name)
{
    if (g.cells.empty()) throw Error("shape", name, "an image grid needs at least one image");
    if (g.columns == 0 || g.scale == 0 || g.scale > 64) throw Error("shape", name, "columns must be positive and scale 1 to 64");
    std::size_t cw = 0, ch = 0;
    for (std::size_t i = 0; i < g.cells.size(); ++i) {
        const Image8& im = g.cells[i].image;
        if (im.width == 0 || im.height == 0 || im.channels != 3 || im.pixels.size() != im.width * im.height * 3)
            throw Error("shape", name, "image " + std::to_string(i) + " ('" + g.cells[i].caption + "') is empty or its pixel count does not match its size");
        cw = std::max(cw, im.width * g.scale), ch = std::max(ch, im.height * g.scale);
    }
    const double gap = 10, caption_size = 14, title_size = 16;
    for (const auto& c : g.cells)  // a caption wider than its image widens every cell, so none is cut off
        cw = std::max(cw, static_cast<std::size_t>(std::ceil(text_width(c.caption, caption_size) + 6)));
    const std::size_t cols = std::min(g.columns, g.cells.size()), rows = (g.cells.size() + cols - 1) / cols;
    // A caption line is reserved only in rows that have a caption (a sheet captions its first row).
    std::vector<bool> row_caption(rows, false);
    for (std::size_t i = 0; i < g.cells.size(); ++i) row_caption[i / cols] = row_caption[i / cols] || !g.cells[i].caption.empty();
    const double title_h = g.title.empty() ? 0 : 1.6 * title_size, caption_h = 1.5 * caption_size;
    double h = gap + title_h;
    for (std::size_t r = 0; r < rows; ++r) h += double(ch) + (row_caption[r] ? caption_h : 0) + gap;
    const double w = std::max(gap + double(cols) * (double(cw) + gap), text_width(g.title, title_size) + 2 * gap);
    Drawing d;
    d.width = static_cast<std::size_t>(std::ceil(w)), d.height = static_cast<std::size_t>(std::ceil(h));
    if (d.width > 16384 || d.height > 16384) throw Error("shape", name, "the grid would be " + std::to_string(d.width) + "x" + std::to_string(d.height) + " pixels; lower scale");
    const Rgb ink{34, 34, 34};
    if (!g.title.empty()) d.text({w / 2, gap + title_size}, g.title, title_size, ink, Anchor::middle);
    double y = gap + title_h;
    for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t c = 0; c < cols && r * cols + c < g.cells.size(); ++c) {
            const auto& cell = g.cells[r * cols + c];
            const double x = (w - double(cols) * (double(cw) + gap) + gap) / 2 + double(c) * (double(cw) + gap);  // centred under a wide title
            const double iw = double(cell.image.width * g.scale), ih = double(cell.image.height * g.scale);
            const double ix = x + (double(cw) - iw) / 2, iy = y + (double(ch) - ih) / 2;  // centred in its cell
            d.image({ix, iy}, {ix + iw, iy + ih}, cell.image);
            if (!cell.caption.empty()) d.text({x + double(cw) / 2, y + double(ch) + 1.1 * caption_size}, cell.caption, caption_size, ink, Anchor::middle);
        }
        y += double(ch) + (row_caption[r] ? caption_h : 0) + gap;
    }
    return d;
}

}  // namespace detail

inline std::string ImageGrid::svg(std::string_view name) const { return detail::to_svg(detail::layout_grid(*this, name)); }
inline Image8 ImageGrid::render(std::string_view name) const { return detail::rasterize(detail::layout_grid(*this, name), font); }

}  // namespace parallax::io
