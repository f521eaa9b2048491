// parallax/sim/nav_env.hpp: the obstacle-avoidance navigation task (AvoidBench's role in the thesis).
//
// Gymnasium-like: reset(seed) -> observation; step(action) -> {observation, reward, terminated,
// truncated, info}. Observation (Decision 15): the left camera's image, Tensor<Shape<S, S, 3>> of
// floats in [0, 1] channels-last, and nav = [goal - p (body), v (body), w_z] (+ global p outdoors),
// 7 or 10 floats. Action (Decision 16): heading-frame velocity and yaw rate, clipped to
// action_space. Reward (17): distance gained, -5 on a crash, +20 on success (14). 10 Hz, 80 s.
//   parallax::sim::IndoorNavEnv env; auto& obs = env.reset(42);
//   auto& r = env.step({1.f, 0.f, 0.f, 0.f});   // r.reward, r.terminated, r.info.progress
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"
#include "parallax/render/stereo.hpp"
#include "parallax/render/target.hpp"
#include "parallax/sim/box_space.hpp"
#include "parallax/sim/collision.hpp"
#include "parallax/sim/flight_stack.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace parallax::sim {

enum class Terrain { indoor, outdoor };

// Every number of Decisions 11-17 as a run-time default; indoor() and outdoor() differ only in the
// Poisson-disk radii of the obstacle maps.
struct NavEnvParams {
    FlightStackParams flight;
    bool evaluation = false;              // map distribution: false = training radii, true = evaluation radius
    double poisson_radius_min = 1.5;      // m, training: U(min, max)
    double poisson_radius_max = 3.0;
    double poisson_radius_evaluation = 3.0;
    double policy_period = 0.1;           // s (10 Hz)
    double time_limit = 80.0;             // s (AvoidBench's t_limit): 800 steps, then truncated
    double drone_radius = 0.25;           // m, the body sphere
    double collision_reward = -5.0;
    double success_reward = 20.0;
    std::array<double, 3> spawn = {-1.8, 0.0, 3.0};  // y replaced by U{spawn_y}
    std::array<int, 2> spawn_y = {-8, 8};
    std::array<double, 3> goal = {32.0, 0.0, 3.0};   // y replaced by U{goal_y}
    std::array<int, 2> goal_y = {-6, 6};
    double spawn_yaw = 0.0;               // rad; 0 faces +x, the goal's direction
    double success_x = 32.0;              // success: x > success_x and within success_radius of the goal
    double success_radius = 6.0;
    float hfov_degrees = 91.f;
    std::array<float, 3> left_camera = {0.2f, 0.f, 0.3f};  // body frame, m
    float baseline = 0.48f;               // right camera this far to the left camera's right
    bool render_right = true;             // the auxiliary tasks need it; off for evaluation-only runs
    bool supersample = false;             // 2x2 supersampling in the rasterizer

    static NavEnvParams indoor() { return {}; }
    static NavEnvParams outdoor()
    {
        NavEnvParams p;
        p.poisson_radius_min = 3.0;
        p.poisson_radius_max = 5.0;
        p.poisson_radius_evaluation = 5.0;
        return p;
    }

    template <class V>
    void fields(V& v)
    {
        v("flight", flight);
        v("evaluation", evaluation);
        v("poisson_radius_min", poisson_radius_min);
        v("poisson_radius_max", poisson_radius_max);
        v("poisson_radius_evaluation", poisson_radius_evaluation);
        v("policy_period", policy_period);
        v("time_limit", time_limit);
        v("drone_radius", drone_radius);
        v("collision_reward", collision_reward);
        v("success_reward", success_reward);
        v("spawn", spawn);
        v("spawn_y", spawn_y);
        v("goal", goal);
        v("goal_y", goal_y);
        v("spawn_yaw", spawn_yaw);
        v("success_x", success_x);
        v("success_radius", success_radius);
        v("hfov_degrees", hfov_degrees);
        v("left_camera", left_camera);
        v("baseline", baseline);
        v("render_right", render_right);
        v("supersample", supersample);
    }
};

// A fully specified episode: a world (hand-built or generated), where the drone starts and where it goes.
struct Episode {
    render::World world;
    Eigen::Vector3d start = Eigen::Vector3d::Zero();
    Eigen::Vector3d goal = Eigen::Vector3d::Zero();
    double yaw = 0.0;
};

struct NavInfo {
    bool collision = false;
    bool success = false;
    Contact contact = Contact::none;
    double progress = 0.0;          // AvoidBench's mission progress, clamped to [0, 1] (Decision 14)
    double distance_to_goal = 0.0;  // m
    double time = 0.0;              // s since reset
    std::size_t steps = 0;          // policy steps since reset
};

namespace detail {
// Decision 15: positions +-40 m, velocities +-5 m/s, yaw rate +-2 rad/s.
template <std::size_t N>
constexpr Box<Shape<N>> nav_space()
{
    Box<Shape<N>> b;
    for (std::size_t i = 0; i < N; ++i) {
        const float m = (i >= 3 && i < 6) ? 5.f : i == 6 ? 2.f : 40.f;
        b.low[i] = -m;
        b.high[i] = m;
    }
    return b;
}
}  // namespace detail

template <Terrain Kind, std::size_t ImageSize = 64>
class NavEnv {
public:
    static constexpr Terrain terrain = Kind;
    static constexpr std::size_t image_size = ImageSize;
    using image_shape = Shape<ImageSize, ImageSize, 3>;  // (H, W, C), floats in [0, 1]
    static constexpr std::size_t nav_dim = Kind == Terrain::indoor ? 7 : 10;
    static constexpr std::size_t action_dim = 4;
    using nav_shape = Shape<nav_dim>;
    using action_shape = Shape<action_dim>;
    using Action = std::array<float, action_dim>;  // (vx, vy, vz) m/s in the heading frame, w_z rad/s
    using Params = NavEnvParams;

    static constexpr UniformBox<image_shape> image_space{0.f, 1.f};
    static constexpr Box<nav_shape> nav_space = detail::nav_space<nav_dim>();
    static constexpr Box<action_shape> action_space{{-1.f, -2.f, -1.f, -1.f}, {3.f, 2.f, 1.f, 1.f}};  // Decision 16

    struct Observation {
        Tensor<image_shape> image{1};      // the left camera, batch 1
        std::array<float, nav_dim> nav{};  // [x_t, y_t, z_t, vx, vy, vz, w_z (, x, y, z)]
    };
    struct StepResult {
        Observation observation;
        float reward = 0.f;
        bool terminated = false;  // crash or success
        bool truncated = false;   // time limit
        NavInfo info;
    };

    explicit NavEnv(const NavEnvParams& params = Kind == Terrain::indoor ? NavEnvParams::indoor() : NavEnvParams::outdoor())
        : p_(params), stack_(params.flight),
          rig_(render::StereoRig::asymmetric(render::Intrinsics::from_hfov(int(ImageSize), int(ImageSize), params.hfov_degrees),
                                             params.baseline, {params.left_camera[0], params.left_camera[1], params.left_camera[2]}))
    {
        PARALLAX_ASSERT(p_.policy_period > 0 && p_.time_limit >= p_.policy_period,
                        "parallax::sim::NavEnv: the policy period must be > 0 and fit in the time limit");
        PARALLAX_ASSERT(p_.drone_radius > 0, "parallax::sim::NavEnv: the drone radius must be > 0");
        PARALLAX_ASSERT(p_.spawn_y[0] <= p_.spawn_y[1] && p_.goal_y[0] <= p_.goal_y[1],
                        "parallax::sim::NavEnv: spawn_y and goal_y are [min, max] ranges");
        max_steps_ = static_cast<std::size_t>(std::llround(p_.time_limit / p_.policy_period));
        left_.resize(int(ImageSize), int(ImageSize));
        right_.resize(int(ImageSize), int(ImageSize));
    }

    const NavEnvParams& params() const noexcept { return p_; }
    std::size_t max_steps() const noexcept { return max_steps_; }

    // A new episode from `seed`: the map (its Poisson radius drawn first in training), then spawn
    // and goal. The same seed gives the same episode, bit for bit.
    const Observation& reset(std::uint64_t seed) { return reset(Rng(seed)); }
    const Observation& reset(const Rng& rng)
    {
        Rng task = rng.split(0);
        Episode e;
        e.start = {p_.spawn[0], double(task.integer(p_.spawn_y[0], p_.spawn_y[1])), p_.spawn[2]};
        e.goal = {p_.goal[0], double(task.integer(p_.goal_y[0], p_.goal_y[1])), p_.goal[2]};
        e.yaw = p_.spawn_yaw;
        // A map whose obstacles touch the spawn point is drawn again (none of the default maps do).
        for (std::uint64_t attempt = 1;; ++attempt) {
            Rng map = rng.split(attempt);
            e.world = make_world(map);
            if (contact(e.world, e.start, p_.drone_radius + 0.5) == Contact::none || attempt == 16) break;
        }
        return reset(std::move(e));
    }
    const Observation& reset(Episode episode)
    {
        episode_ = std::move(episode);
        state_ = stack_.multirotor().hover_state(episode_.start, episode_.yaw);
        stack_.reset(state_);
        result_.reward = 0.f;
        result_.terminated = result_.truncated = false;
        result_.info = {};
        result_.info.contact = contact(episode_.world, state_.position, p_.drone_radius);
        result_.info.distance_to_goal = (episode_.goal - state_.position).norm();
        result_.info.progress = progress(state_.position);
        started_ = true;
        observe();
        return result_.observation;
    }

    const StepResult& step(const Action& action)
    {
        PARALLAX_ASSERT(started_ && !done(), "parallax::sim::NavEnv::step: call reset() first, and again after an episode ends");
        Action a = action;
        for (float v : a) PARALLAX_ASSERT(std::isfinite(v), "parallax::sim::NavEnv::step: the action must be finite");
        action_space.clip(a.data());
        const VelocityCommand cmd{{a[0], a[1], a[2]}, a[3]};

        const double before = (episode_.goal - state_.position).norm();
        const int n = stack_.multirotor().substeps_for(p_.policy_period);
        const double dt = p_.policy_period / n;
        // Broad phase once per step: within one period the drone moves at most |v| T + a_max T^2 / 2,
        // so only obstacles that close can be touched in any of the sub-steps.
        const double t = p_.policy_period;
        const double a_max = stack_.multirotor().collective_thrust_max() + stack_.multirotor().params().gravity;
        const double reach = state_.velocity.norm() * t + 0.5 * a_max * t * t + p_.drone_radius;
        near_.clear();
        for (const render::Obstacle& o : episode_.world.obstacles)
            if (distance_squared(o, state_.position) < reach * reach) near_.push_back(o);
        Contact hit = Contact::none;
        for (int i = 0; i < n && hit == Contact::none; ++i) {
            stack_.fly(state_, cmd, dt);
            hit = contact(near_, episode_.world.bounds, state_.position, p_.drone_radius);
        }
        NavInfo& info = result_.info;
        ++info.steps;
        info.time += p_.policy_period;
        info.contact = hit;
        info.distance_to_goal = (episode_.goal - state_.position).norm();
        info.progress = progress(state_.position);
        info.collision = hit != Contact::none;
        info.success = !info.collision && state_.position.x() > p_.success_x && info.distance_to_goal < p_.success_radius;
        double reward = before - info.distance_to_goal;
        if (info.collision) reward += p_.collision_reward;
        if (info.success) reward += p_.success_reward;
        result_.reward = static_cast<float>(reward);
        result_.terminated = info.collision || info.success;
        result_.truncated = !result_.terminated && info.steps >= max_steps_;
        observe();
        return result_;
    }

    bool done() const noexcept { return result_.terminated || result_.truncated; }
    const StepResult& last() const noexcept { return result_; }
    const Observation& observation() const noexcept { return result_.observation; }
    const MultirotorState& state() const noexcept { return state_; }
    const Episode& episode() const noexcept { return episode_; }
    const render::StereoRig& rig() const noexcept { return rig_; }
    // The frames behind the observation, for the auxiliary tasks: RGB8 and metric depth (+inf = sky).
    // The right one is rendered only when params().render_right.
    const render::RenderTarget& left_frame() const noexcept { return left_; }
    const render::RenderTarget& right_frame() const noexcept { return right_; }

    // AvoidBench's CalMissionProgress: 1 - |a.b| / |a|^2 with a = goal - start, b = p - goal.
    double progress(const Eigen::Vector3d& p) const noexcept
    {
        const Eigen::Vector3d a = episode_.goal - episode_.start, b = p - episode_.goal;
        const double aa = a.squaredNorm();
        return aa > 0 ? std::clamp(1.0 - std::abs(a.dot(b)) / aa, 0.0, 1.0) : 1.0;
    }

    // RGB8 (H, W, 3) -> floats in [0, 1], the observation's image encoding.
    static void to_float_image(const render::RenderTarget& frame, float* out) noexcept
    {
        constexpr float scale = 1.f / 255.f;
        for (std::size_t i = 0; i < frame.rgb.size(); ++i) out[i] = float(frame.rgb[i]) * scale;
    }

private:
    render::World make_world(Rng& map) const
    {
        const double r = p_.evaluation ? p_.poisson_radius_evaluation : map.uniform_double(p_.poisson_radius_min, p_.poisson_radius_max);
        if constexpr (Kind == Terrain::indoor) {
            render::IndoorParams ip;
            ip.poisson_radius = float(r);
            return render::make_indoor(ip, map);
        } else {
            render::OutdoorParams op;
            op.poisson_radius = float(r);
            return render::make_outdoor(op, map);
        }
    }

    void observe()
    {
        const Eigen::Quaternionf q = state_.attitude.cast<float>();
        const Eigen::Vector3f pos = state_.position.cast<float>();
        render::draw(episode_.world.scene, rig_.left(q, pos), left_, {p_.supersample});
        if (p_.render_right) render::draw(episode_.world.scene, rig_.right(q, pos), right_, {p_.supersample});
        to_float_image(left_, result_.observation.image.data());

        const Eigen::Matrix3d r_t = state_.attitude.toRotationMatrix().transpose();
        const Eigen::Vector3d goal = r_t * (episode_.goal - state_.position);
        const Eigen::Vector3d v = r_t * state_.velocity;
        auto& nav = result_.observation.nav;
        for (int i = 0; i < 3; ++i) {
            nav[std::size_t(i)] = float(goal[i]);
            nav[std::size_t(3 + i)] = float(v[i]);
        }
        nav[6] = float(state_.body_rates.z());
        if constexpr (nav_dim == 10)
            for (int i = 0; i < 3; ++i) nav[std::size_t(7 + i)] = float(state_.position[i]);
        nav_space.clip(nav.data());
    }

    NavEnvParams p_;
    FlightStack stack_;
    render::StereoRig rig_;
    std::size_t max_steps_ = 0;
    Episode episode_;
    MultirotorState state_;
    render::RenderTarget left_, right_;
    std::vector<render::Obstacle> near_;  // the obstacles this step can reach
    StepResult result_;
    bool started_ = false;
};

using IndoorNavEnv = NavEnv<Terrain::indoor>;
using OutdoorNavEnv = NavEnv<Terrain::outdoor>;

}  // namespace parallax::sim
