// The CNN nets against the PyTorch reference of scripts/make_golden_nets.py (U_Net, U_Net_NoSkip at Base 2, 32x32).
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"

#include "parity.hpp"

using namespace parallax;

namespace {
void check_leftovers(const std::vector<std::string>& unexpected)
{
    CHECK(unexpected.size() == 5 * 2 + 4 * 3);  // one per BatchNorm2d: 2 per conv_block, 1 per up_conv
    for (const auto& n : unexpected) CHECK_MESSAGE(parity::ends_with(n, ".num_batches_tracked"), n);
}
}  // namespace

TEST_CASE("CnnUNet matches PyTorch's U_Net: outputs, gradients, running statistics")
{
    const auto rep = parity::run<CnnUNet<Shape<32, 32, 3>, 2>>("cnn_unet");
    check_leftovers(rep.unexpected);
    CHECK(rep.grads_checked == 5 * 8 + 3 + 4 * (4 + 8) + 2);
    CHECK(rep.grads_absent == 0);
}

TEST_CASE("CnnEncoderDecoder matches PyTorch's U_Net_NoSkip, also on two threads")
{
    ThreadPool pool(2);
    const auto rep = parity::run<CnnEncoderDecoder<Shape<32, 32, 3>, 2>>("cnn_ed", &pool);
    check_leftovers(rep.unexpected);
    CHECK(rep.grads_checked == 5 * 8 + 3 + 4 * (4 + 8) + 2);
}

// In double the only difference left is the golden files' float32 storage, so any wiring or formula
// slip shows far above it; the float cases above bound what float32 arithmetic adds.
TEST_CASE("CnnUNet and CnnEncoderDecoder in double match PyTorch to float32 storage precision")
{
    const parity::Tolerance tight{1e-6, 1e-6, 1e-9};
    check_leftovers(parity::run<CnnUNet<Shape<32, 32, 3>, 2, double>>("cnn_unet", nullptr, tight).unexpected);
    check_leftovers(parity::run<CnnEncoderDecoder<Shape<32, 32, 3>, 2, double>>("cnn_ed", nullptr, tight).unexpected);
}
