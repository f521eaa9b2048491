// parallax/layers/swin_block.hpp: one Swin Transformer block (Liu et al. 2021, Eq. 3), pre-norm.
//
// Shape<H, W, C> -> Shape<H, W, C>:  h = x + DropPath(WindowAttention(LN1(x)));
//                                    y = h + DropPath(fc2(GELU(fc1(LN2(h)))))     (MLP ratio 4)
// Parameter names follow timm's SwinTransformerBlock (norm1, attn.qkv, attn.proj,
// attn.relative_position_bias_table, norm2, mlp.fc1, mlp.fc2), so the thesis code's state_dict
// loads by name. The window clamp rule lives in WindowAttention. The drop-path rate is run-time.
//   SwinBlock<3, 8, 4>::bind<Shape<32, 32, 96>> block;   // 3 heads, window 8, shift 4
//   block.drop_path.rate = 0.0142857f;
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/drop_path.hpp"
#include "parallax/layers/gelu.hpp"
#include "parallax/layers/layer_norm.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/layers/window_attention.hpp"

namespace parallax {

namespace detail {
// SwinBlock but its shift, which only its attention's tables hold (detail::WindowAttentionCore):
// a stage's plain and shifted blocks share one compiled copy.
template <ShapeType InShape, std::size_t Heads, std::size_t Window, std::size_t MlpRatio, class T>
struct SwinBlockCore {
    static_assert(InShape::rank == 3, "parallax::SwinBlock: input must be a token map Shape<H, W, C>");
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t channels = InShape::dim(2);
    static constexpr std::size_t hidden = MlpRatio * channels;
    using Hidden = with_last<InShape, hidden>;
    static constexpr std::uint32_t version = 1;

    LayerNormLayer<InShape, T> norm1;
    WindowAttentionCore<InShape, Heads, Window, T> attn;
    LayerNormLayer<InShape, T> norm2;
    struct Mlp {
        LinearLayer<InShape, hidden, true, T> fc1;   // (4C, C)
        GELULayer<Hidden, T> act;
        LinearLayer<Hidden, channels, true, T> fc2;  // (C, 4C)
    } mlp;
    DropPathLayer<InShape, T> drop_path;  // one rate, drawn independently for each branch (timm)

    static constexpr std::size_t window = decltype(attn)::window;

    struct Cache {
        typename LayerNormLayer<InShape, T>::Cache norm1, norm2;
        typename WindowAttentionCore<InShape, Heads, Window, T>::Cache attn;
        typename DropPathLayer<InShape, T>::Cache drop1, drop2;
        typename LinearLayer<InShape, hidden, true, T>::Cache fc1;
        typename LinearLayer<Hidden, channels, true, T>::Cache fc2;
        typename GELULayer<Hidden, T>::Cache act;
        Tensor<InShape, T> n1, h, n2;   // (H, W, C) each: what backward reads (the branches' outputs it does not)
        Tensor<Hidden, T> f1;           // (H, W, 4C): GELU's input; its output is recomputed in backward
    };

    explicit SwinBlockCore(std::size_t shift) : attn(shift) {}

    void init(Rng& rng)
    {
        Rng a = rng.split(0), b = rng.split(1), c = rng.split(2);
        norm1.init(a);
        norm2.init(a);
        attn.init(b);
        // timm _init_weights: every Linear trunc_normal(0.02), bias 0.
        fill_truncated_normal(mlp.fc1.weight.value, c, T(0), T(0.02), T(-2), T(2));
        mlp.fc1.bias.value.zero();
        fill_truncated_normal(mlp.fc2.weight.value, c, T(0), T(0.02), T(-2), T(2));
        mlp.fc2.bias.value.zero();
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        // Each branch's output, before and after DropPath, lives for this call only: backward needs
        // neither (DropPath keeps its mask; the projections' weight gradients read their inputs).
        Workspace::Frame frame;
        auto branch = frame.take<InShape, T>(x.batch()), dropped = frame.take<InShape, T>(x.batch());
        auto g = frame.take<Hidden, T>(x.batch());
        norm1.forward(x, c.n1, c.norm1, ctx);
        attn.forward(c.n1, branch, c.attn, ctx);
        drop_path.forward(branch, dropped, c.drop1, ctx);
        c.h.resize(x.batch());
        kernels::add(x.data(), dropped.data(), c.h.data(), x.size());
        norm2.forward(c.h, c.n2, c.norm2, ctx);
        mlp.fc1.forward(c.n2, c.f1, c.fc1, ctx);
        mlp.act.forward(c.f1, g, c.act, ctx);
        mlp.fc2.forward(g, branch, c.fc2, ctx);
        drop_path.forward(branch, dropped, c.drop2, ctx);
        y.resize(x.batch());
        kernels::add(c.h.data(), dropped.data(), y.data(), x.size());
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // the gradients inside the block live for this call only
        auto d_c = frame.take<InShape, T>(x.batch()), d_c2 = frame.take<InShape, T>(x.batch()), dh = frame.take<InShape, T>(x.batch());
        // MLP branch: dy flows to h directly and through the branch. DropPath, the Linears and the
        // attention read no output, and DropPath its input only for the batch size: dy (below, dh)
        // stands in for the tensors the cache does not keep.
        drop_path.backward(dy, dy, dy, d_c, c.drop2, ctx);
        mlp_backward(d_c, d_c2, c, ctx);
        norm2.backward(c.h, c.n2, d_c2, dh, c.norm2, ctx);
        kernels::add(dh.data(), dy.data(), dh.data(), x.size());
        // Attention branch.
        drop_path.backward(dh, dh, dh, d_c, c.drop1, ctx);
        attn.backward(c.n1, dh, d_c, d_c2, c.attn, ctx);
        norm1.backward(x, c.n1, d_c2, dx, c.norm1, ctx);
        kernels::add(dx.data(), dh.data(), dx.data(), x.size());
        (void)y;
    }

    // The MLP's backward, from the gradient of fc2's output to that of fc1's input (also timed alone
    // by bench/swin_step). GELU's output g, which fc2's weight gradient reads, is recomputed from its
    // input in the pass that takes GELU's gradient (one erf for both); that pass needs fc2's dx
    // first, so fc2's backward runs in its two halves. A (H, W, 4C) tensor per block, the largest of
    // its cache, is then not kept from forward.
    void mlp_backward(const Tensor<InShape, T>& d_out, Tensor<InShape, T>& d_in, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;
        auto d_hidden = frame.take<Hidden, T>(d_out.batch()), d_hidden2 = frame.take<Hidden, T>(d_out.batch()), g = frame.take<Hidden, T>(d_out.batch());
        mlp.fc2.backward_input(d_out, d_hidden, ctx);
        kernels::for_blocks(ctx.pool, c.f1.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::gelu_forward_backward(c.f1.data() + b, d_hidden.data() + b, g.data() + b, d_hidden2.data() + b, e - b);
        });
        mlp.fc2.backward_params(g, d_out, ctx);
        mlp.fc1.backward(c.n2, c.f1, d_hidden2, d_in, c.fc1, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        norm1.visit_parameters(prefixed("norm1", f));
        attn.visit_parameters(prefixed("attn", f));
        norm2.visit_parameters(prefixed("norm2", f));
        mlp.fc1.visit_parameters(prefixed("mlp.fc1", f));
        mlp.fc2.visit_parameters(prefixed("mlp.fc2", f));
    }
};

}  // namespace detail

template <ShapeType InShape, std::size_t Heads, std::size_t Window, std::size_t Shift, std::size_t MlpRatio = 4, class T = float>
struct SwinBlockLayer : detail::SwinBlockCore<InShape, Heads, Window, MlpRatio, T> {
    using Core = detail::SwinBlockCore<InShape, Heads, Window, MlpRatio, T>;
    static constexpr std::size_t shift = WindowAttentionLayer<InShape, Heads, Window, Shift, T>::shift;
    SwinBlockLayer() : Core(shift) {}
};

template <std::size_t Heads, std::size_t Window, std::size_t Shift = 0, std::size_t MlpRatio = 4>
struct SwinBlock {
    template <ShapeType InShape, class T = float>
    using bind = SwinBlockLayer<InShape, Heads, Window, Shift, MlpRatio, T>;
};

}  // namespace parallax
