// tests/fuzz/png_fuzz.cpp: io::read_png (8-bit, any channels and RGB exact), io::read_png16 and
// the read_png_into / read_png16_into tensor readers, on one file.
#include "fuzz.hpp"

#include "parallax/io/png.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto path = parallax_fuzz::scratch_dir() / "input.png";
    parallax_fuzz::put_file(path, data, size);
    try {
        const io::Image8 img = io::read_png(path);
        if (img.pixels.size() != img.width * img.height * img.channels) parallax_fuzz::fail("read_png: pixel count does not match the size");
    } catch (const parallax::Error&) {
    }
    try {
        (void)io::read_png(path, 3, io::Channels::exact);
    } catch (const parallax::Error&) {
    }
    try {
        const io::Image16 img = io::read_png16(path, 0);
        if (img.pixels.size() != img.width * img.height * img.channels) parallax_fuzz::fail("read_png16: pixel count does not match the size");
    } catch (const parallax::Error&) {
    }
    try {
        Tensor<Shape<8, 8, 3>> t(2);
        io::read_png_into(path, t, 1, io::Channels::convert);
    } catch (const parallax::Error&) {
    }
    try {
        Tensor<Shape<8, 8, 1>> t(1);
        io::read_png16_into(path, t, 0, 1e-3f);
    } catch (const parallax::Error&) {
    }
    return 0;
}
