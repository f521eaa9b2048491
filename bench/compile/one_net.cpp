// bench/compile/one_net.cpp: the smallest real program around one view-synthesis net, for
// scripts/compile_times.py. It builds the net named by PARALLAX_NET (cnn_ed, cnn_unet, swin_ed or
// swin_unet; CPU preset, 64x64), loads weights from a safetensors file when the one named exists, runs training
// steps (forward, Smooth L1, backward, AdamW) and saves the weights: what a user's own training
// program instantiates, so its compile time is what a user waits for. Not a CMake target: it exists
// to be compiled (and run: `one_net [STEPS] [WEIGHTS.safetensors]`).
#ifndef PARALLAX_NET
#define PARALLAX_NET cnn_ed
#endif
// The preprocessor compares numbers, not names: each name maps to one.

#include "parallax/io/safetensors.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#define PARALLAX_NET_cnn_ed 1
#define PARALLAX_NET_cnn_unet 2
#define PARALLAX_NET_swin_ed 3
#define PARALLAX_NET_swin_unet 4
#define PARALLAX_CAT2(a, b) a##b
#define PARALLAX_CAT(a, b) PARALLAX_CAT2(a, b)
#define PARALLAX_NET_ID PARALLAX_CAT(PARALLAX_NET_, PARALLAX_NET)

#if PARALLAX_NET_ID == 1
#include "parallax/nets/cnn_encoder_decoder.hpp"
using Net = parallax::CnnEncoderDecoderCpu<parallax::Shape<64, 64, 3>>;
#elif PARALLAX_NET_ID == 2
#include "parallax/nets/cnn_unet.hpp"
using Net = parallax::CnnUNetCpu<parallax::Shape<64, 64, 3>>;
#elif PARALLAX_NET_ID == 3
#include "parallax/nets/swin_encoder_decoder.hpp"
using Net = parallax::SwinEncoderDecoderCpu<parallax::Shape<64, 64, 3>>;
#elif PARALLAX_NET_ID == 4
#include "parallax/nets/swin_unet.hpp"
using Net = parallax::SwinUNetCpu<parallax::Shape<64, 64, 3>>;
#else
#error "PARALLAX_NET must be cnn_ed, cnn_unet, swin_ed or swin_unet"
#endif

int main(int argc, char** argv)
{
    using namespace parallax;
    const int steps = argc > 1 ? std::stoi(argv[1]) : 2;
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    if (argc > 2 && std::filesystem::exists(argv[2])) io::load_safetensors(argv[2], *net);
    vision::ViewSynthesisTrainOptions o;
    vision::ViewSynthesisTrainer trainer(*net, o, 8, 1);
    Tensor<Net::in_shape> left(8), right(8);
    fill_uniform(left, rng, 0.f, 1.f), fill_uniform(right, rng, 0.f, 1.f);
    for (int s = 0; s < steps; ++s) std::printf("step %d: loss %.5f\n", s + 1, trainer.train_step(left, right).loss);
    if (argc > 2) io::save_safetensors(argv[2], *net);
    return 0;
}
