// parallax/rl/actor_critic.hpp: SB3's MlpPolicy: separate tanh MLPs for a diagonal Gaussian policy and the value.
//
// policy: ObsDim -> Hidden -> Hidden -> ActDim (the mean), tanh; log_std: one learned value per
// action dimension (state-independent, init 0); value: ObsDim -> Hidden -> Hidden -> 1, tanh.
// Orthogonal initialisation with gains sqrt(2) (hidden), 0.01 (policy head), 1 (value head), zero
// biases (SPEC §4.4, Decision 18). Names: "pi.0.weight", ..., "log_std", "vf.4.bias".
//   ActorCritic<3, 1> ac; ac.init(rng);
#pragma once

#include "parallax/layers/linear.hpp"
#include "parallax/layers/tanh.hpp"
#include "parallax/nets/sequential.hpp"
#include "parallax/rl/orthogonal.hpp"

#include <cmath>
#include <numbers>

namespace parallax::rl {

template <std::size_t ObsDim, std::size_t ActDim, std::size_t Hidden = 64, class T = float>
struct ActorCritic {
    static constexpr std::size_t observation_dim = ObsDim, action_dim = ActDim, hidden = Hidden;
    using ObsShape = Shape<ObsDim>;
    using PolicyNet = SequentialLayer<ObsShape, T, Linear<Hidden>, Tanh, Linear<Hidden>, Tanh, Linear<ActDim>>;
    using ValueNet = SequentialLayer<ObsShape, T, Linear<Hidden>, Tanh, Linear<Hidden>, Tanh, Linear<1>>;

    PolicyNet pi;
    ValueNet vf;
    Param<Shape<ActDim>, T> log_std;  // (ActDim)

    void init(Rng& rng, double log_std_init = 0.0)
    {
        Rng a = rng.split(0), b = rng.split(1);
        init_mlp(pi, a, 0.01);
        init_mlp(vf, b, 1.0);
        log_std.value.fill(T(log_std_init));
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        pi.visit_parameters(prefixed("pi", f));
        f(std::string_view("log_std"), log_std);
        vf.visit_parameters(prefixed("vf", f));
    }

    // log N(a; mean, exp(log_std)) summed over action dimensions.
    static double log_prob(const T* a, const T* mean, const T* log_std) noexcept
    {
        double s = 0;
        for (std::size_t i = 0; i < ActDim; ++i) {
            const double z = (double(a[i]) - double(mean[i])) * std::exp(-double(log_std[i]));
            s += -0.5 * z * z - double(log_std[i]) - 0.5 * std::log(2 * std::numbers::pi);
        }
        return s;
    }
    double entropy() const noexcept
    {
        double s = 0;
        for (std::size_t i = 0; i < ActDim; ++i) s += 0.5 + 0.5 * std::log(2 * std::numbers::pi) + double(log_std.value[i]);
        return s;
    }

private:
    template <class Net>
    static void init_mlp(Net& net, Rng& rng, double head_gain)
    {
        auto init_linear = [&](auto& layer, double gain) {
            using L = std::remove_cvref_t<decltype(layer)>;
            orthogonal_init(layer.weight.data(), L::out_features, L::in_features, gain, rng);
            layer.bias.value.zero();
        };
        init_linear(net.template get<0>(), std::sqrt(2.0));
        init_linear(net.template get<2>(), std::sqrt(2.0));
        init_linear(net.template get<4>(), head_gain);
    }
};

}  // namespace parallax::rl
