// The Swin nets against the PyTorch reference of scripts/make_golden_nets.py (SwinTransformer_cfg1 and
// SwinTransformer_wh_skipv2 at embed 4, heads 1/2/4/8, patch 2, window 4, 32x32, drop_path_rate 0).
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"

#include "parity.hpp"

#include <algorithm>

using namespace parallax;

template <class T>
using SmallUNet = SwinUNet<Shape<32, 32, 3>, 4, 4, 2, Depths<2, 2, 2, 2>, Heads<1, 2, 4, 8>, T>;
template <class T>
using SmallED = SwinEncoderDecoder<Shape<32, 32, 3>, 4, 4, 2, Depths<2, 2, 2, 2>, Heads<1, 2, 4, 8>, T>;

namespace {
const auto no_drop_path = [](auto& net) { net.set_drop_path_rate(0.f); };

// What a thesis checkpoint holds beyond the net's parameters: every block's relative_position_index,
// the attention masks of the blocks that still shift after the clamp (16x16 and 8x8 stages, encoder
// and decoder), and for the encoder-decoder the constructed-but-unused concat_back_dim and up_linear.
void check_leftovers(std::vector<std::string> unexpected, bool skips)
{
    std::size_t index = 0, mask = 0, unused = 0;
    for (const auto& n : unexpected) {
        if (parity::ends_with(n, ".attn.relative_position_index")) ++index;
        else if (parity::ends_with(n, ".attn_mask")) ++mask;
        else if (!skips && (n.rfind("concat_back_dim.", 0) == 0 || n.rfind("up_linear.", 0) == 0)) ++unused;
        else FAIL_CHECK("unexpected tensor " << n);
    }
    CHECK(index == 14);  // 4 encoder stages and layers_up.1..3, 2 blocks each
    CHECK(mask == 4);
    CHECK(unused == (skips ? 0u : 8u));
}
}  // namespace

TEST_CASE("SwinUNet matches PyTorch's SwinTransformer_cfg1: outputs and gradients")
{
    const auto rep = parity::run<SmallUNet<float>>("swin_unet", nullptr, {}, no_drop_path);
    check_leftovers(rep.unexpected, true);
    CHECK(rep.grads_checked > 150);
    CHECK(rep.grads_absent == 0);
}

TEST_CASE("SwinEncoderDecoder matches PyTorch's SwinTransformer_wh_skipv2, also on two threads")
{
    ThreadPool pool(2);
    const auto rep = parity::run<SmallED<float>>("swin_ed", &pool, {}, no_drop_path);
    check_leftovers(rep.unexpected, false);
    CHECK(rep.grads_checked > 150);
}

TEST_CASE("SwinUNet and SwinEncoderDecoder in double match PyTorch to float32 storage precision")
{
    const parity::Tolerance tight{1e-6, 1e-6, 1e-9};
    check_leftovers(parity::run<SmallUNet<double>>("swin_unet", nullptr, tight, no_drop_path).unexpected, true);
    check_leftovers(parity::run<SmallED<double>>("swin_ed", nullptr, tight, no_drop_path).unexpected, false);
}
