#include "parallax/nets/cnn_encoder_decoder.hpp"

#include "cnn_net_checks.hpp"

using namespace parallax;

// All four thesis input sizes build (type checks only: instantiating a forward per size would cost compile time).
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<64, 64, 3>>::bottleneck_shape, Shape<4, 4, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<224, 224, 3>>::bottleneck_shape, Shape<14, 14, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<128, 384, 3>>::bottleneck_shape, Shape<8, 24, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<96, 384, 3>>::bottleneck_shape, Shape<6, 24, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<128, 384, 3>>::Level5::out_shape, Shape<16, 48, 448>>);  // SPEC §1.4 table
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<224, 224, 3>>::Level3::out_shape, Shape<112, 112, 112>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<128, 384, 3>>::Level5::conv_in_shape, Shape<16, 48, 448>>);  // no concat
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<96, 384, 3>>::out_shape, Shape<96, 384, 3>>);
static_assert(std::is_same_v<CnnEncoderDecoderCpu<Shape<64, 64, 3>>::Head::out_shape, Shape<64, 64, 3>>);
// SPEC §1.6: the bottleneck alone, 896 x 4 x 4 at 64x64 and 896 x 2 x 2 at 32x32 (App. D).
static_assert(CnnEncoderDecoderPaper<Shape<64, 64, 3>>::Latent::feature_size == 14'336);
static_assert(CnnEncoderDecoderPaper<Shape<32, 32, 3>>::Latent::feature_size == 3'584);

using Tiny = CnnEncoderDecoder<Shape<16, 16, 3>, 2, double>;

TEST_CASE("CnnEncoderDecoder: parameter count and state_dict names of the paper preset")
{
    cnn_net_checks::check_paper_preset<CnnEncoderDecoderPaper<Shape<64, 64, 3>>>(
        24'843'787,  // SPEC §1.4 (every module is used)
        {"Conv1.conv.0.weight", "Conv1.conv.1.bias", "Conv5.conv.4.weight", "image_identity_merge.merge.weight",
         "image_identity_merge.norm.weight", "image_identity_merge.norm.bias", "Up5.up.1.weight", "Up5.up.2.bias",
         "Small_conv5.conv.0.weight", "Small_conv2.conv.3.bias", "Conv.weight", "Conv.bias"},
        5 * 8 + 3 + 4 * (4 + 8) + 2, {"Small_conv5.conv.4.running_var", "Up2.up.2.running_mean"}, 5 * 4 + 4 * (2 + 4));
}

TEST_CASE("CnnEncoderDecoder: the CPU preset runs at 64x64; encode + decode is forward; no allocation in steady state")
{
    cnn_net_checks::check_runs<CnnEncoderDecoderCpu<Shape<64, 64, 3>>>();
}

TEST_CASE("CnnEncoderDecoder: parameter gradients match finite differences (Base 2, 16x16, double)")
{
    cnn_net_checks::check_gradients<Tiny>({"Conv1.conv.0.weight", "Conv3.conv.1.weight", "Conv5.conv.3.bias",
                                           "image_identity_merge.merge.weight", "image_identity_merge.norm.bias", "Up5.up.1.weight",
                                           "Small_conv5.conv.0.weight", "Up3.up.2.weight", "Small_conv2.conv.4.bias", "Conv.weight",
                                           "Conv.bias"});
}

TEST_CASE("CnnEncoderDecoder: save/load round trip")
{
    cnn_net_checks::check_round_trip<Tiny>();
}
