// python/src/env.cpp: parallax.NavEnv and parallax.VecEnv, the Gymnasium API over sim::NavEnv and
// sim::VecEnv (both worlds, 64 or 32 px).
//
// The four C++ environment types sit behind one small virtual interface (AnyNavEnv, AnyVecEnv) so
// the pybind11 code is written, and compiled, once. Observations are fresh numpy arrays filled
// straight from the render target (one memcpy of the RGB8 frame, 12 KB at 64 px): a view into the
// environment's own buffers would change under a caller who keeps it (a replay buffer would see
// later frames), and the copy costs ~1 us against a step's ~0.5 ms. Steps run with the GIL released.
#include "bindings.hpp"

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/sim/nav_env.hpp"
#include "parallax/sim/vec_env.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <time.h>

namespace py = pybind11;

namespace parallax::python {
namespace {

using sim::NavInfo;
using sim::Terrain;

struct StepOut {
    float reward = 0.f;
    bool terminated = false, truncated = false;
    NavInfo info;
};

// --- the four environment types behind one interface -------------------------------------------
class AnyNavEnv {
public:
    virtual ~AnyNavEnv() = default;
    virtual void reset(const Rng& rng) = 0;
    virtual void reset(sim::Episode e) = 0;
    virtual StepOut step(const std::array<float, 4>& a) = 0;
    virtual bool done() const = 0;
    virtual const NavInfo& info() const = 0;
    virtual const render::RenderTarget& left() const = 0;
    virtual const render::RenderTarget& right() const = 0;
    virtual const float* nav() const = 0;
    virtual const sim::MultirotorState& state() const = 0;
    virtual const sim::Episode& episode() const = 0;
    virtual const render::StereoRig& rig() const = 0;
    virtual const sim::NavEnvParams& params() const = 0;
    virtual std::size_t max_steps() const = 0;
    std::size_t size = 0, nav_dim = 0;  // image side, observation length
};

template <class Env>
class NavEnvOf final : public AnyNavEnv {
public:
    explicit NavEnvOf(const sim::NavEnvParams& p) : env_(p)
    {
        size = Env::image_size;
        nav_dim = Env::nav_dim;
    }
    void reset(const Rng& rng) override { env_.reset(rng); }
    void reset(sim::Episode e) override { env_.reset(std::move(e)); }
    StepOut step(const std::array<float, 4>& a) override
    {
        const auto& r = env_.step(a);
        return {r.reward, r.terminated, r.truncated, r.info};
    }
    bool done() const override { return env_.done(); }
    const NavInfo& info() const override { return env_.last().info; }
    const render::RenderTarget& left() const override { return env_.left_frame(); }
    const render::RenderTarget& right() const override { return env_.right_frame(); }
    const float* nav() const override { return env_.observation().nav.data(); }
    const sim::MultirotorState& state() const override { return env_.state(); }
    const sim::Episode& episode() const override { return env_.episode(); }
    const render::StereoRig& rig() const override { return env_.rig(); }
    const sim::NavEnvParams& params() const override { return env_.params(); }
    std::size_t max_steps() const override { return env_.max_steps(); }

private:
    Env env_;
};

class AnyVecEnv {
public:
    virtual ~AnyVecEnv() = default;
    virtual void reset(std::uint64_t seed) = 0;
    virtual void step(std::span<const std::array<float, 4>> actions) = 0;
    virtual StepOut transition(std::size_t i) const = 0;
    virtual const NavInfo& reset_info(std::size_t i) const = 0;  // env i's info as its episode began
    virtual const render::RenderTarget& left(std::size_t i) const = 0;
    virtual const render::RenderTarget& right(std::size_t i) const = 0;
    virtual const float* nav(std::size_t i) const = 0;
    virtual const float* final_image(std::size_t i) const = 0;  // (H, W, 3) in [0, 1]
    virtual const float* final_nav(std::size_t i) const = 0;
    virtual const sim::MultirotorState& state(std::size_t i) const = 0;
    virtual const render::StereoRig& rig() const = 0;
    virtual std::size_t max_steps() const = 0;
    std::size_t n = 0, size = 0, nav_dim = 0;
};

template <class Env>
class VecEnvOf final : public AnyVecEnv {
public:
    VecEnvOf(std::size_t count, const sim::NavEnvParams& p, ThreadPool* pool) : envs_(count, p, pool)
    {
        n = count;
        size = Env::image_size;
        nav_dim = Env::nav_dim;
    }
    void reset(std::uint64_t seed) override { envs_.reset(seed); }
    void step(std::span<const std::array<float, 4>> actions) override { envs_.step(actions); }
    StepOut transition(std::size_t i) const override
    {
        const auto& t = envs_.transition(i);
        return {t.reward, t.terminated, t.truncated, t.info};
    }
    const NavInfo& reset_info(std::size_t i) const override { return envs_.env(i).last().info; }
    const render::RenderTarget& left(std::size_t i) const override { return envs_.env(i).left_frame(); }
    const render::RenderTarget& right(std::size_t i) const override { return envs_.env(i).right_frame(); }
    const float* nav(std::size_t i) const override { return envs_.observation(i).nav.data(); }
    const float* final_image(std::size_t i) const override { return envs_.final_observation(i).image.data(); }
    const float* final_nav(std::size_t i) const override { return envs_.final_observation(i).nav.data(); }
    const sim::MultirotorState& state(std::size_t i) const override { return envs_.env(i).state(); }
    const render::StereoRig& rig() const override { return envs_.env(0).rig(); }
    std::size_t max_steps() const override { return envs_.env(0).max_steps(); }

private:
    sim::VecEnv<Env> envs_;
};

Terrain terrain_of(const std::string& world)
{
    if (world == "indoor") return Terrain::indoor;
    if (world == "outdoor") return Terrain::outdoor;
    throw Error("parallax.NavEnv: world must be 'indoor' or 'outdoor', got '" + world + "'");
}
void check_resolution(int resolution)
{
    if (resolution != 64 && resolution != 32)
        throw Error("parallax.NavEnv: resolution must be 64 or 32 (the thesis's two image sizes), got " + std::to_string(resolution));
}

// The world's defaults, then the caller's keys (a JSON object made from the Python keyword
// arguments): unknown keys and wrong types are parallax.Error with the key and a suggestion.
sim::NavEnvParams params_of(Terrain t, const std::string& params_json)
{
    sim::NavEnvParams p = t == Terrain::indoor ? sim::NavEnvParams::indoor() : sim::NavEnvParams::outdoor();
    if (!params_json.empty()) io::apply_json_text(p, params_json, "parallax.NavEnv(**params)");
    return p;
}

std::unique_ptr<AnyNavEnv> make_env(Terrain t, int resolution, const sim::NavEnvParams& p)
{
    check_resolution(resolution);
    if (t == Terrain::indoor) {
        if (resolution == 64) return std::make_unique<NavEnvOf<sim::NavEnv<Terrain::indoor, 64>>>(p);
        return std::make_unique<NavEnvOf<sim::NavEnv<Terrain::indoor, 32>>>(p);
    }
    if (resolution == 64) return std::make_unique<NavEnvOf<sim::NavEnv<Terrain::outdoor, 64>>>(p);
    return std::make_unique<NavEnvOf<sim::NavEnv<Terrain::outdoor, 32>>>(p);
}
std::unique_ptr<AnyVecEnv> make_vec_env(std::size_t n, Terrain t, int resolution, const sim::NavEnvParams& p, ThreadPool* pool)
{
    check_resolution(resolution);
    if (t == Terrain::indoor) {
        if (resolution == 64) return std::make_unique<VecEnvOf<sim::NavEnv<Terrain::indoor, 64>>>(n, p, pool);
        return std::make_unique<VecEnvOf<sim::NavEnv<Terrain::indoor, 32>>>(n, p, pool);
    }
    if (resolution == 64) return std::make_unique<VecEnvOf<sim::NavEnv<Terrain::outdoor, 64>>>(n, p, pool);
    return std::make_unique<VecEnvOf<sim::NavEnv<Terrain::outdoor, 32>>>(n, p, pool);
}

// --- numpy helpers ----------------------------------------------------------------------------
using FloatIn = py::array_t<float, py::array::c_style | py::array::forcecast>;

py::array_t<std::uint8_t> rgb_array(const render::RenderTarget& t)
{
    py::array_t<std::uint8_t> a({py::ssize_t(t.height), py::ssize_t(t.width), py::ssize_t(3)});
    std::memcpy(a.mutable_data(), t.rgb.data(), t.rgb.size());
    return a;
}
py::array_t<float> depth_array(const render::RenderTarget& t)
{
    py::array_t<float> a({py::ssize_t(t.height), py::ssize_t(t.width)});
    std::memcpy(a.mutable_data(), t.depth.data(), t.depth.size() * sizeof(float));
    return a;
}
py::array_t<float> disparity_array(const render::StereoRig& rig, const render::RenderTarget& t)
{
    py::array_t<float> a({py::ssize_t(t.height), py::ssize_t(t.width)});
    float* out = a.mutable_data();
    for (std::size_t i = 0; i < t.depth.size(); ++i) out[i] = rig.disparity(t.depth[i]);
    return a;
}
py::array_t<double> vec3(const Eigen::Vector3d& v) { return py::array_t<double>(3, v.data()); }

std::array<float, 4> action_of(const FloatIn& a, const char* who)
{
    if (a.size() != 4) throw Error(std::string(who) + ": the action has 4 numbers (vx, vy, vz in m/s, heading frame; yaw rate in rad/s), got " + std::to_string(a.size()));
    return {a.data()[0], a.data()[1], a.data()[2], a.data()[3]};
}

py::dict info_dict(const NavInfo& i)
{
    py::dict d;
    d["collision"] = i.collision;
    d["success"] = i.success;
    d["contact"] = std::string(sim::to_string(i.contact));
    d["progress"] = i.progress;
    d["distance_to_goal"] = i.distance_to_goal;
    d["time"] = i.time;
    d["steps"] = i.steps;
    return d;
}
py::dict state_dict(const sim::MultirotorState& s)
{
    py::dict d;
    d["position"] = vec3(s.position);
    d["velocity"] = vec3(s.velocity);
    d["attitude"] = py::array_t<double>(4, std::array<double, 4>{s.attitude.w(), s.attitude.x(), s.attitude.y(), s.attitude.z()}.data());
    d["body_rates"] = vec3(s.body_rates);
    d["time"] = s.time;
    return d;
}
py::dict intrinsics_dict(const render::StereoRig& rig)
{
    const render::Intrinsics& k = rig.intrinsics;
    py::dict d;
    d["width"] = k.width;
    d["height"] = k.height;
    d["fx"] = k.fx;
    d["fy"] = k.fy;
    d["cx"] = k.cx;
    d["cy"] = k.cy;
    d["baseline"] = rig.baseline;
    return d;
}

Eigen::Vector3d point_of(const py::handle& h, const char* key)
{
    const auto v = h.cast<std::vector<double>>();
    if (v.size() != 3) throw Error(std::string("parallax.NavEnv.reset: options['") + key + "'] must be 3 numbers (x, y, z in m)");
    return {v[0], v[1], v[2]};
}

// options={"start": ..., "goal": ...} asks for a hand-built episode, the C++ tests' empty room:
// the warehouse's bounds (or options["bounds"]), the given obstacles for collisions, nothing drawn.
sim::Episode episode_of(const py::dict& options, Terrain t)
{
    for (auto item : options) {
        const auto k = item.first.cast<std::string>();
        if (k != "start" && k != "goal" && k != "yaw" && k != "obstacles" && k != "bounds")
            throw Error("parallax.NavEnv.reset: unknown option '" + k + "' (known: start, goal, yaw, obstacles, bounds)");
    }
    if (!options.contains("start") || !options.contains("goal"))
        throw Error("parallax.NavEnv.reset: a hand-built episode needs both options['start'] and options['goal']");
    sim::Episode e;
    const float inf = std::numeric_limits<float>::infinity();
    e.world.bounds = t == Terrain::indoor ? render::Bounds{-6.f, 40.f, -12.f, 12.f, 0.f, 9.f, true} : render::Bounds{-6.f, 40.f, -10.f, 10.f, 0.f, inf, false};
    if (options.contains("bounds")) {
        const auto b = options["bounds"].cast<std::vector<double>>();
        if (b.size() != 7) throw Error("parallax.NavEnv.reset: options['bounds'] is (x_min, x_max, y_min, y_max, z_floor, z_ceiling, walls)");
        e.world.bounds = {float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(b[4]), float(b[5]), b[6] != 0};
    }
    e.start = point_of(options["start"], "start");
    e.goal = point_of(options["goal"], "goal");
    if (options.contains("yaw")) e.yaw = options["yaw"].cast<double>();
    if (options.contains("obstacles"))
        for (auto o : options["obstacles"]) {
            const auto t6 = o.cast<py::tuple>();
            if (t6.size() != 4) throw Error("parallax.NavEnv.reset: an obstacle is (kind, (x, y, z), radius, height), kind 'cylinder', 'sphere' or 'box'");
            const auto kind = t6[0].cast<std::string>();
            render::Obstacle ob{};
            if (kind == "cylinder") ob.kind = render::Obstacle::Kind::cylinder;
            else if (kind == "sphere") ob.kind = render::Obstacle::Kind::sphere;
            else if (kind == "box") ob.kind = render::Obstacle::Kind::box;
            else throw Error("parallax.NavEnv.reset: obstacle kind must be 'cylinder', 'sphere' or 'box', got '" + kind + "'");
            ob.centre = point_of(t6[1], "obstacles").cast<float>();
            ob.radius = t6[2].cast<float>();
            ob.height = t6[3].cast<float>();
            e.world.obstacles.push_back(ob);
        }
    return e;
}

std::uint64_t entropy_seed()
{
    std::random_device rd;  // Gymnasium seeds an unseeded first reset from the OS as well
    return (std::uint64_t(rd()) << 32) ^ rd();
}

// --- parallax.NavEnv ----------------------------------------------------------------------------
class PyNavEnv {
public:
    PyNavEnv(const std::string& world, int resolution, const std::string& params_json)
        : terrain_(terrain_of(world)), world_(world), env_(make_env(terrain_, resolution, params_of(terrain_, params_json))) {}

    // reset(seed=s) is the C++ env.reset(s), bit for bit; the k-th reset() without a seed after it
    // starts the episode of Rng(s).split(k), so one seed fixes a whole sequence of episodes.
    py::tuple reset(std::optional<std::uint64_t> seed, std::optional<py::dict> options)
    {
        if (seed || !seeded_) {
            seed_ = seed ? *seed : entropy_seed();
            seeded_ = true;
            episode_ = 0;
        } else {
            ++episode_;
        }
        if (options && options->size() > 0) {
            sim::Episode e = episode_of(*options, terrain_);
            py::gil_scoped_release nogil;
            env_->reset(std::move(e));
        } else {
            const Rng rng = episode_ == 0 ? Rng(seed_) : Rng(seed_).split(episode_);
            py::gil_scoped_release nogil;
            env_->reset(rng);
        }
        return py::make_tuple(observation(), info_dict(env_->info()));
    }

    py::tuple step(const FloatIn& action)
    {
        const auto a = action_of(action, "parallax.NavEnv.step");
        StepOut r;
        {
            py::gil_scoped_release nogil;
            r = env_->step(a);
        }
        return py::make_tuple(observation(), r.reward, r.terminated, r.truncated, info_dict(r.info));
    }

    py::dict observation() const
    {
        py::dict d;
        d["image"] = rgb_array(env_->left());
        d["nav"] = py::array_t<float>(py::ssize_t(env_->nav_dim), env_->nav());
        return d;
    }
    py::array_t<std::uint8_t> left_image() const { return rgb_array(env_->left()); }
    py::array_t<std::uint8_t> right_image() const
    {
        if (!env_->params().render_right) throw Error("parallax.NavEnv.right_image: this env was made with render_right=False");
        return rgb_array(env_->right());
    }
    py::array_t<float> depth() const { return depth_array(env_->left()); }
    py::array_t<float> disparity() const { return disparity_array(env_->rig(), env_->left()); }
    py::dict state() const { return state_dict(env_->state()); }
    py::dict episode() const
    {
        const sim::Episode& e = env_->episode();
        py::dict d;
        d["start"] = vec3(e.start);
        d["goal"] = vec3(e.goal);
        d["yaw"] = e.yaw;
        d["obstacles"] = e.world.obstacles.size();
        return d;
    }
    std::string params_json() const { return io::to_json(env_->params()).dump(); }

    const std::string& world() const { return world_; }
    std::size_t resolution() const { return env_->size; }
    std::size_t nav_dim() const { return env_->nav_dim; }
    std::size_t max_steps() const { return env_->max_steps(); }
    bool done() const { return env_->done(); }
    py::dict intrinsics() const { return intrinsics_dict(env_->rig()); }
    std::optional<std::uint64_t> seed() const { return seeded_ ? std::optional(seed_) : std::nullopt; }

private:
    Terrain terrain_;
    std::string world_;
    std::unique_ptr<AnyNavEnv> env_;
    std::uint64_t seed_ = 0, episode_ = 0;
    bool seeded_ = false;
};

// --- parallax.VecEnv ----------------------------------------------------------------------------
class PyVecEnv {
public:
    PyVecEnv(std::size_t n, const std::string& world, int resolution, std::optional<std::size_t> threads, const std::string& params_json)
        : world_(world)
    {
        if (n == 0) throw Error("parallax.VecEnv: needs at least one environment");
        const std::size_t t = threads ? *threads : std::min(n, default_thread_count());
        if (t == 0) throw Error("parallax.VecEnv: threads must be >= 1");
        if (t > 1) pool_ = std::make_unique<ThreadPool>(t);  // once, for the life of the VecEnv
        const Terrain terrain = terrain_of(world);
        const sim::NavEnvParams p = params_of(terrain, params_json);
        envs_ = make_vec_env(n, terrain, resolution, p, pool_.get());
        render_right_ = p.render_right;
        actions_.resize(n);
    }

    py::tuple reset(std::optional<std::uint64_t> seed, std::optional<py::dict> options)
    {
        if (options && options->size() > 0) throw Error("parallax.VecEnv.reset: no options are supported (hand-built episodes are NavEnv's)");
        seed_ = seed ? *seed : entropy_seed();
        py::array_t<std::uint8_t> images = image_batch();
        {
            py::gil_scoped_release nogil;
            envs_->reset(seed_);
            copy_images(images.mutable_data());
        }
        started_ = true;
        return py::make_tuple(observation(images), infos(false));
    }

    // Same-step autoreset (SB3's VecEnv, Gymnasium 0.26-0.29's vector envs): the observation of an
    // env whose episode ended in this step is its next episode's first one; the terminal one is in
    // info["final_observation"][i], its info in info["final_info"][i] (masks "_final_observation",
    // "_final_info").
    py::tuple step(const FloatIn& actions)
    {
        if (!started_) throw Error("parallax.VecEnv.step: call reset() first");
        const std::size_t n = envs_->n;
        if (actions.size() != py::ssize_t(4 * n) || (actions.ndim() != 2 && !(actions.ndim() == 1 && n == 1)))
            throw Error("parallax.VecEnv.step: actions must be (" + std::to_string(n) + ", 4), got " + std::to_string(actions.size()) + " numbers");
        const float* a = actions.data();
        for (std::size_t i = 0; i < n; ++i) actions_[i] = {a[4 * i], a[4 * i + 1], a[4 * i + 2], a[4 * i + 3]};
        py::array_t<std::uint8_t> images = image_batch();
        {
            py::gil_scoped_release nogil;
            envs_->step(actions_);
            copy_images(images.mutable_data());
        }
        py::array_t<float> rewards{py::ssize_t(n)};
        py::array_t<bool> terminated{py::ssize_t(n)}, truncated{py::ssize_t(n)};
        for (std::size_t i = 0; i < n; ++i) {
            const StepOut t = envs_->transition(i);
            rewards.mutable_data()[i] = t.reward;
            terminated.mutable_data()[i] = t.terminated;
            truncated.mutable_data()[i] = t.truncated;
        }
        return py::make_tuple(observation(images), rewards, terminated, truncated, infos(true));
    }

    py::array_t<std::uint8_t> left_images() const
    {
        py::array_t<std::uint8_t> images = image_batch();
        copy_images(images.mutable_data());
        return images;
    }
    py::array_t<std::uint8_t> right_images() const
    {
        if (!render_right_) throw Error("parallax.VecEnv.right_images: these envs were made with render_right=False");
        py::array_t<std::uint8_t> images = image_batch();
        const std::size_t frame = envs_->size * envs_->size * 3;
        for (std::size_t i = 0; i < envs_->n; ++i) std::memcpy(images.mutable_data() + i * frame, envs_->right(i).rgb.data(), frame);
        return images;
    }
    py::array_t<float> depths(bool disparity) const
    {
        const py::ssize_t s = py::ssize_t(envs_->size);
        py::array_t<float> d({py::ssize_t(envs_->n), s, s});
        const std::size_t frame = envs_->size * envs_->size;
        for (std::size_t i = 0; i < envs_->n; ++i) {
            const auto& depth = envs_->left(i).depth;
            float* out = d.mutable_data() + i * frame;
            for (std::size_t j = 0; j < frame; ++j) out[j] = disparity ? envs_->rig().disparity(depth[j]) : depth[j];
        }
        return d;
    }
    py::dict state(std::size_t i) const
    {
        if (i >= envs_->n) throw py::index_error("parallax.VecEnv.state: env index out of range");
        return state_dict(envs_->state(i));
    }

    std::size_t num_envs() const { return envs_->n; }
    const std::string& world() const { return world_; }
    std::size_t resolution() const { return envs_->size; }
    std::size_t nav_dim() const { return envs_->nav_dim; }
    std::size_t max_steps() const { return envs_->max_steps(); }
    std::size_t threads() const { return pool_ ? pool_->size() : 1; }
    py::dict intrinsics() const { return intrinsics_dict(envs_->rig()); }

private:
    py::array_t<std::uint8_t> image_batch() const
    {
        const py::ssize_t s = py::ssize_t(envs_->size);
        return py::array_t<std::uint8_t>({py::ssize_t(envs_->n), s, s, py::ssize_t(3)});
    }
    void copy_images(std::uint8_t* out) const
    {
        const std::size_t frame = envs_->size * envs_->size * 3;
        for (std::size_t i = 0; i < envs_->n; ++i) std::memcpy(out + i * frame, envs_->left(i).rgb.data(), frame);
    }
    py::dict observation(const py::array_t<std::uint8_t>& images) const
    {
        const std::size_t n = envs_->n, d = envs_->nav_dim;
        py::array_t<float> nav({py::ssize_t(n), py::ssize_t(d)});
        for (std::size_t i = 0; i < n; ++i) std::memcpy(nav.mutable_data() + i * d, envs_->nav(i), d * sizeof(float));
        py::dict o;
        o["image"] = images;
        o["nav"] = nav;
        return o;
    }
    // Gymnasium's vector info: one array per key, an entry per env.
    py::dict infos(bool with_finals) const
    {
        const std::size_t n = envs_->n;
        py::array_t<bool> collision{py::ssize_t(n)}, success{py::ssize_t(n)}, finished{py::ssize_t(n)};
        py::array_t<std::int8_t> contact{py::ssize_t(n)};
        py::array_t<double> progress{py::ssize_t(n)}, distance{py::ssize_t(n)}, time{py::ssize_t(n)};
        py::array_t<std::int64_t> steps{py::ssize_t(n)};
        bool any = false;
        for (std::size_t i = 0; i < n; ++i) {
            StepOut t = envs_->transition(i);
            if (!with_finals) t.info = envs_->reset_info(i);  // after reset(): the new episodes' infos
            collision.mutable_data()[i] = t.info.collision;
            success.mutable_data()[i] = t.info.success;
            contact.mutable_data()[i] = std::int8_t(t.info.contact);
            progress.mutable_data()[i] = t.info.progress;
            distance.mutable_data()[i] = t.info.distance_to_goal;
            time.mutable_data()[i] = t.info.time;
            steps.mutable_data()[i] = std::int64_t(t.info.steps);
            finished.mutable_data()[i] = with_finals && (t.terminated || t.truncated);
            any = any || finished.data()[i];
        }
        py::dict d;
        d["collision"] = collision;
        d["success"] = success;
        d["contact"] = contact;  // codes into parallax.CONTACTS
        d["progress"] = progress;
        d["distance_to_goal"] = distance;
        d["time"] = time;
        d["steps"] = steps;
        if (any) {
            const py::object empty = py::module_::import("numpy").attr("empty");
            py::object finals = empty(n, py::arg("dtype") = "object"), final_infos = empty(n, py::arg("dtype") = "object");
            const std::size_t s = envs_->size, pixels = s * s * 3;
            for (std::size_t i = 0; i < n; ++i) {
                if (!finished.data()[i]) {
                    finals[py::int_(i)] = py::none();
                    final_infos[py::int_(i)] = py::none();
                    continue;
                }
                // The terminal frame survives only as the observation's floats b / 255: rounding
                // b / 255 * 255 gives back the byte exactly.
                py::array_t<std::uint8_t> img({py::ssize_t(s), py::ssize_t(s), py::ssize_t(3)});
                const float* f = envs_->final_image(i);
                for (std::size_t j = 0; j < pixels; ++j) img.mutable_data()[j] = std::uint8_t(std::lrint(f[j] * 255.f));
                py::dict o;
                o["image"] = img;
                o["nav"] = py::array_t<float>(py::ssize_t(envs_->nav_dim), envs_->final_nav(i));
                finals[py::int_(i)] = o;
                final_infos[py::int_(i)] = info_dict(envs_->transition(i).info);
            }
            d["final_observation"] = finals;
            d["_final_observation"] = finished;
            d["final_info"] = final_infos;
            d["_final_info"] = finished;
        }
        return d;
    }

    std::string world_;
    std::unique_ptr<ThreadPool> pool_;  // before envs_, which points to it
    std::unique_ptr<AnyVecEnv> envs_;
    std::vector<std::array<float, 4>> actions_;
    std::uint64_t seed_ = 0;
    bool started_ = false, render_right_ = true;
};

// bench/python's C++ side: the same env stepped from C++ with the same actions, no Python in the
// loop, in the same process and build as the binding. Returns the steps' thread CPU seconds.
double cpp_step_loop(const std::string& world, int resolution, const FloatIn& actions, std::uint64_t seed, const std::string& params_json)
{
    const Terrain t = terrain_of(world);
    auto env = make_env(t, resolution, params_of(t, params_json));
    const std::size_t steps = std::size_t(actions.size() / 4);
    std::vector<std::array<float, 4>> a(steps);
    for (std::size_t i = 0; i < steps; ++i) a[i] = {actions.data()[4 * i], actions.data()[4 * i + 1], actions.data()[4 * i + 2], actions.data()[4 * i + 3]};
    py::gil_scoped_release nogil;
    std::uint64_t episode = 0;
    env->reset(Rng(seed));
    // Thread CPU time, as Python's time.thread_time(): on a loaded machine wall time mostly
    // measures the other processes.
    auto cpu = [] {
        timespec ts;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
    };
    double seconds = 0;
    for (std::size_t i = 0; i < steps; ++i) {
        if (env->done()) env->reset(Rng(seed).split(++episode));  // resets are not timed (as in Python's loop)
        const double t0 = cpu();
        env->step(a[i]);
        seconds += cpu() - t0;
    }
    return seconds;
}

// The same for a VecEnv: `actions` is (steps, n, 4); the envs auto-reset inside their steps.
double cpp_vec_step_loop(std::size_t n, const std::string& world, int resolution, std::size_t threads, const FloatIn& actions,
                         std::uint64_t seed, const std::string& params_json)
{
    const Terrain t = terrain_of(world);
    std::unique_ptr<ThreadPool> pool = threads > 1 ? std::make_unique<ThreadPool>(threads) : nullptr;
    auto envs = make_vec_env(n, t, resolution, params_of(t, params_json), pool.get());
    const std::size_t steps = std::size_t(actions.size()) / (4 * n);
    std::vector<std::array<float, 4>> a(steps * n);
    for (std::size_t i = 0; i < a.size(); ++i) a[i] = {actions.data()[4 * i], actions.data()[4 * i + 1], actions.data()[4 * i + 2], actions.data()[4 * i + 3]};
    py::gil_scoped_release nogil;
    envs->reset(seed);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t s = 0; s < steps; ++s) envs->step(std::span<const std::array<float, 4>>(a.data() + s * n, n));
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void bind_env(py::module_& m)
{
    py::tuple contacts(6);
    for (int c = 0; c < 6; ++c) contacts[std::size_t(c)] = std::string(sim::to_string(sim::Contact(c)));
    m.attr("CONTACTS") = contacts;
    m.attr("ACTION_LOW") = py::array_t<float>(4, sim::IndoorNavEnv::action_space.low.data());
    m.attr("ACTION_HIGH") = py::array_t<float>(4, sim::IndoorNavEnv::action_space.high.data());
    m.attr("NAV_LOW_OUTDOOR") = py::array_t<float>(10, sim::OutdoorNavEnv::nav_space.low.data());
    m.attr("NAV_HIGH_OUTDOOR") = py::array_t<float>(10, sim::OutdoorNavEnv::nav_space.high.data());

    py::class_<PyNavEnv>(m, "_NavEnv", py::dynamic_attr())
        .def(py::init<const std::string&, int, const std::string&>(), py::arg("world"), py::arg("resolution"), py::arg("params_json"))
        .def("reset", &PyNavEnv::reset, py::kw_only(), py::arg("seed") = py::none(), py::arg("options") = py::none())
        .def("step", &PyNavEnv::step, py::arg("action"))
        .def("observation", &PyNavEnv::observation, "The current observation {'image', 'nav'} (a fresh copy)")
        .def("left_image", &PyNavEnv::left_image, "The left camera's RGB8 frame, (H, W, 3) uint8 (the observation's image)")
        .def("right_image", &PyNavEnv::right_image, "The right camera's RGB8 frame, (H, W, 3) uint8")
        .def("depth", &PyNavEnv::depth, "Depth of the left view, (H, W) float32 metres along the optical axis; inf = sky")
        .def("disparity", &PyNavEnv::disparity, "Ground-truth disparity of the left view, (H, W) float32 pixels; 0 = sky")
        .def("state", &PyNavEnv::state, "The drone's state: position, velocity (world), attitude (w, x, y, z), body_rates, time")
        .def("episode", &PyNavEnv::episode, "The episode: start, goal, yaw, number of obstacles")
        .def("params_json", &PyNavEnv::params_json)
        .def_property_readonly("world", &PyNavEnv::world)
        .def_property_readonly("resolution", &PyNavEnv::resolution)
        .def_property_readonly("nav_dim", &PyNavEnv::nav_dim)
        .def_property_readonly("max_steps", &PyNavEnv::max_steps)
        .def_property_readonly("done", &PyNavEnv::done)
        .def_property_readonly("intrinsics", &PyNavEnv::intrinsics)
        .def_property_readonly("seed", &PyNavEnv::seed);

    py::class_<PyVecEnv>(m, "_VecEnv", py::dynamic_attr())
        .def(py::init<std::size_t, const std::string&, int, std::optional<std::size_t>, const std::string&>(), py::arg("n"), py::arg("world"),
             py::arg("resolution"), py::arg("threads"), py::arg("params_json"))
        .def("reset", &PyVecEnv::reset, py::kw_only(), py::arg("seed") = py::none(), py::arg("options") = py::none())
        .def("step", &PyVecEnv::step, py::arg("actions"))
        .def("left_images", &PyVecEnv::left_images, "(N, H, W, 3) uint8: the observations' images")
        .def("right_images", &PyVecEnv::right_images, "(N, H, W, 3) uint8: the right cameras' frames")
        .def("depths", [](const PyVecEnv& e) { return e.depths(false); }, "(N, H, W) float32: depth of the left views, inf = sky")
        .def("disparities", [](const PyVecEnv& e) { return e.depths(true); }, "(N, H, W) float32: ground-truth disparity, 0 = sky")
        .def("state", &PyVecEnv::state, py::arg("i"))
        .def_property_readonly("num_envs", &PyVecEnv::num_envs)
        .def_property_readonly("world", &PyVecEnv::world)
        .def_property_readonly("resolution", &PyVecEnv::resolution)
        .def_property_readonly("nav_dim", &PyVecEnv::nav_dim)
        .def_property_readonly("max_steps", &PyVecEnv::max_steps)
        .def_property_readonly("threads", &PyVecEnv::threads)
        .def_property_readonly("intrinsics", &PyVecEnv::intrinsics);

    m.def("_cpp_step_loop", &cpp_step_loop, py::arg("world"), py::arg("resolution"), py::arg("actions"), py::arg("seed"), py::arg("params_json"));
    m.def("_cpp_vec_step_loop", &cpp_vec_step_loop, py::arg("n"), py::arg("world"), py::arg("resolution"), py::arg("threads"), py::arg("actions"),
          py::arg("seed"), py::arg("params_json"));
}

}  // namespace parallax::python
