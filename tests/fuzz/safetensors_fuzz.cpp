// tests/fuzz/safetensors_fuzz.cpp: io::parse_safetensors, then io::from_safetensors into two small
// nets (a conv kernel, permuted OIHW -> OHWI, and an MLP), strict and not.
#include "fuzz.hpp"

#include "parallax/io/safetensors.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

namespace {
using SafetensorsConvNet = parallax::SequentialLayer<parallax::Shape<4, 4, 2>, float, parallax::Conv2d<3, 3, 1, 1>>;
using SafetensorsMlp = parallax::SequentialLayer<parallax::Shape<4>, double, parallax::Linear<3>, parallax::Linear<2>>;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    const std::span<const char> bytes(reinterpret_cast<const char*>(data), size);
    io::SafeTensors st;
    try {
        st = io::parse_safetensors(bytes, "fuzz.safetensors");
    } catch (const parallax::Error&) {
        return 0;
    }
    for (const bool strict : {true, false}) {
        try {
            auto net = std::make_unique<SafetensorsConvNet>();
            (void)io::from_safetensors(*net, st, "fuzz.safetensors", strict);
        } catch (const parallax::Error&) {
        }
        try {
            auto net = std::make_unique<SafetensorsMlp>();
            (void)io::from_safetensors(*net, st, "fuzz.safetensors", strict);
        } catch (const parallax::Error&) {
        }
    }
    for (const auto& [name, t] : st.tensors) {
        try {
            (void)t.values<float>("fuzz.safetensors", name);
        } catch (const parallax::Error&) {
        }
    }
    return 0;
}
