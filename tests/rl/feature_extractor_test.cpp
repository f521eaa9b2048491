#include "parallax/rl/feature_extractor.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace parallax;
using rl::AuxTask;

using Img64 = Shape<64, 64, 3>;
using Small = CnnEncoderDecoder<Shape<16, 16, 3>, 4>;
using SmallUNet = CnnUNet<Shape<16, 16, 3>, 4>;

TEST_CASE("AuxFeatureExtractor: feature sizes per architecture (SPEC §1.6 at the CPU preset)")
{
    static_assert(rl::AuxFeatureExtractor<CnnEncoderDecoderCpu<Img64>, AuxTask::view_synthesis>::feature_size == 4 * 4 * 256);
    static_assert(rl::AuxFeatureExtractor<CnnEncoderDecoderCpu<Img64>, AuxTask::depth_output>::feature_size == 64 * 64);
    static_assert(rl::AuxFeatureExtractor<CnnUNetCpu<Img64>, AuxTask::view_synthesis>::feature_size
                  == 4 * 4 * 256 + 8 * 8 * 128 + 16 * 16 * 64 + 32 * 32 * 32 + 64 * 64 * 16);
    static_assert(rl::AuxFeatureExtractor<SwinEncoderDecoderCpu<Img64>, AuxTask::autoencoder>::feature_size == 4 * 4 * 256);
    static_assert(rl::AuxFeatureExtractor<SwinUNetCpu<Img64>, AuxTask::view_synthesis>::feature_size
                  == 4 * 4 * 256 + 32 * 32 * 32 + 16 * 16 * 64 + 8 * 8 * 128 + 64 * 64 * 3);
    static_assert(rl::AuxFeatureExtractor<CnnEncoderDecoderPaper<Img64>, AuxTask::view_synthesis>::feature_size == 14336);
    CHECK(rl::aux_task_from_name("depth_bottleneck") == AuxTask::depth_bottleneck);
    CHECK(rl::to_string(AuxTask::view_synthesis) == "view_synthesis");
    CHECK_THROWS_AS(rl::aux_task_from_name("depth"), parallax::Error);
}

TEST_CASE("AuxFeatureExtractor: features are the encoder's latent, bottleneck first then skips deep to shallow")
{
    rl::AuxFeatureExtractor<SmallUNet, AuxTask::view_synthesis> fx;
    Rng rng(2);
    fx.init(rng);
    Tensor<Shape<16, 16, 3>> img(2);
    fill_uniform(img, rng, 0.f, 1.f);
    std::vector<float> f(2 * fx.feature_size);
    Context ctx;
    fx.features(img, f.data(), ctx);
    SmallUNet::Latent z;
    SmallUNet::Cache c;
    fx.net.encode(img, z, c, ctx);
    const float* b1 = f.data() + fx.feature_size;  // sample 1
    CHECK(b1[0] == z.bottleneck.sample(1)[0]);
    const std::size_t off4 = decltype(z.bottleneck)::shape::size;
    CHECK(b1[off4] == z.skip4.sample(1)[0]);
    const std::size_t last = fx.feature_size - 1;
    CHECK(b1[last] == z.skip1.sample(1)[decltype(z.skip1)::shape::size - 1]);
}

TEST_CASE("AuxFeatureExtractor: depth targets and depth-output features")
{
    rl::AuxFeatureExtractor<Small, AuxTask::depth_output> fx;
    fx.depth_max = 10.f;
    std::vector<float> depth(16 * 16, 5.f);
    depth[3] = INFINITY;
    depth[4] = 25.f;
    Tensor<Shape<16, 16, 3>> t;
    fx.depth_target(depth.data(), 1, t);
    CHECK(t[0] == doctest::Approx(0.5f));
    CHECK(t[2] == doctest::Approx(0.5f));
    CHECK(t[9] == 1.f);
    CHECK(t[12] == 1.f);
    Rng rng(3);
    fx.init(rng);
    Tensor<Shape<16, 16, 3>> img(1);
    fill_uniform(img, rng, 0.f, 1.f);
    std::vector<float> f(fx.feature_size);
    Context ctx;
    fx.features(img, f.data(), ctx);
    Tensor<Shape<16, 16, 3>> y;
    Small::Cache c;
    Context eval{Mode::eval};
    fx.net.forward(img, 0.f, y, c, eval);
    CHECK(f[17] == y[17 * 3]);  // channel 0 of the predicted depth
}
