#include "parallax/sim/nav_env.hpp"

#include "parallax/io/json_config.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>

using namespace parallax;
using namespace parallax::sim;
using Kind = render::Obstacle::Kind;

namespace {
// A hand-built world: the warehouse's walls, floor and ceiling, nothing drawn, the given obstacles.
Episode empty_room(Eigen::Vector3d start, Eigen::Vector3d goal, std::vector<render::Obstacle> obstacles = {})
{
    Episode e;
    e.world.bounds = {-6.f, 40.f, -12.f, 12.f, 0.f, 9.f, true};
    e.world.obstacles = std::move(obstacles);
    e.start = start;
    e.goal = goal;
    return e;
}
template <class Env>
const typename Env::StepResult* fly_until_done(Env& env, const typename Env::Action& a, int max_steps = 1000)
{
    const typename Env::StepResult* r = nullptr;
    for (int i = 0; i < max_steps && !env.done(); ++i) r = &env.step(a);
    return r;
}
}  // namespace

TEST_CASE("NavEnv: spaces are compile-time facts")
{
    static_assert(IndoorNavEnv::nav_dim == 7 && OutdoorNavEnv::nav_dim == 10);
    static_assert(IndoorNavEnv::action_dim == 4);
    static_assert(std::is_same_v<IndoorNavEnv::image_shape, Shape<64, 64, 3>>);
    static_assert(std::is_same_v<decltype(IndoorNavEnv::nav_space)::shape, Shape<7>>);
    static_assert(IndoorNavEnv::action_space.low[0] == -1.f && IndoorNavEnv::action_space.high[0] == 3.f);
    static_assert(IndoorNavEnv::action_space.high[1] == 2.f && IndoorNavEnv::action_space.high[3] == 1.f);
    static_assert(OutdoorNavEnv::nav_space.high[4] == 5.f && OutdoorNavEnv::nav_space.high[6] == 2.f &&
                  OutdoorNavEnv::nav_space.high[9] == 40.f);
    static_assert(IndoorNavEnv::image_space.high == 1.f);
    static_assert(std::is_same_v<NavEnv<Terrain::indoor, 32>::image_shape, Shape<32, 32, 3>>);
    IndoorNavEnv env;
    CHECK(env.max_steps() == 800);
}

TEST_CASE("NavEnv: a generated episode follows Decision 13 and its observation Decision 15")
{
    IndoorNavEnv env;
    const auto& obs = env.reset(7);
    const Episode& e = env.episode();
    CHECK(e.start.x() == -1.8);
    CHECK(e.start.z() == 3.0);
    CHECK(e.start.y() == std::round(e.start.y()));
    CHECK(std::abs(e.start.y()) <= 8.0);
    CHECK(e.goal.x() == 32.0);
    CHECK(std::abs(e.goal.y()) <= 6.0);
    CHECK(!e.world.obstacles.empty());
    CHECK(e.world.bounds.walls);
    // Hovering at the start facing +x: the goal in the body frame is goal - start.
    CHECK(obs.nav[0] == doctest::Approx(32.0 + 1.8));
    CHECK(obs.nav[1] == doctest::Approx(e.goal.y() - e.start.y()));
    CHECK(obs.nav[2] == doctest::Approx(0.0));
    for (std::size_t i = 3; i < 7; ++i) CHECK(obs.nav[i] == 0.f);
    // The image is the left frame in [0, 1], and the right eye sees something else.
    CHECK(IndoorNavEnv::image_space.contains(obs.image.data()));
    CHECK(obs.image[100] == doctest::Approx(env.left_frame().rgb[100] / 255.f));
    CHECK(env.left_frame().rgb != env.right_frame().rgb);
    CHECK(env.left_frame().depth.size() == 64 * 64);
}

TEST_CASE("NavEnv: the goal is seen in the body frame")
{
    IndoorNavEnv env;
    Episode e = empty_room({0, 0, 3}, {10, 0, 3});
    e.yaw = std::numbers::pi / 2;  // facing +y: the goal (ahead in x) lies to the right, body -y
    const auto& obs = env.reset(std::move(e));
    CHECK(obs.nav[0] == doctest::Approx(0.0).epsilon(1e-6));
    CHECK(obs.nav[1] == doctest::Approx(-10.0));
    // Flying "forward" now moves the drone along world +y.
    for (int i = 0; i < 20; ++i) env.step({1.f, 0.f, 0.f, 0.f});
    CHECK(env.state().velocity.y() > 0.9);
    CHECK(std::abs(env.state().velocity.x()) < 0.05);
    CHECK(env.observation().nav[3] == doctest::Approx(env.state().velocity.norm()).epsilon(0.02));
}

TEST_CASE("NavEnv: crashing into a cylinder ends the episode with the penalty")
{
    IndoorNavEnv env;
    env.reset(empty_room({0, 0, 3}, {30, 0, 3}, {{Kind::cylinder, {5.f, 0.f, 0.f}, 0.5f, 6.f}}));
    double sum = 0;
    const IndoorNavEnv::StepResult* r = nullptr;
    while (!env.done()) sum += (r = &env.step({1.f, 0.f, 0.f, 0.f}))->reward;
    CHECK(r->terminated);
    CHECK(!r->truncated);
    CHECK(r->info.collision);
    CHECK(!r->info.success);
    CHECK(r->info.contact == Contact::obstacle);
    // It stops where the sphere touches: x = 5 - 0.5 - 0.25.
    CHECK(env.state().position.x() == doctest::Approx(4.25).epsilon(0.01));
    CHECK(sum == doctest::Approx(env.state().position.x() - 0.0 - 5.0).epsilon(1e-4));
    CHECK(r->info.progress == doctest::Approx(4.25 / 30).epsilon(0.01));
    CHECK_THROWS_AS(env.step({0.f, 0.f, 0.f, 0.f}), parallax::Error);
    // At full speed into a thin pole: the per-step broad phase must not lose it.
    env.reset(empty_room({0, 0, 3}, {30, 0, 3}, {{Kind::cylinder, {9.f, 0.f, 0.f}, 0.25f, 6.f}}));
    r = fly_until_done(env, {3.f, 0.f, 0.f, 0.f}, 50);
    CHECK(env.state().velocity.x() > 2.5);
    CHECK(r->info.contact == Contact::obstacle);
    CHECK(env.state().position.x() == doctest::Approx(8.5).epsilon(0.01));
}

TEST_CASE("NavEnv: walls, floor and ceiling are crashes; outdoors leaving |y| <= 10 is one")
{
    IndoorNavEnv env;
    env.reset(empty_room({0, 10, 3}, {30, 0, 3}));
    const auto* r = fly_until_done(env, {0.f, 2.f, 0.f, 0.f});
    CHECK(r->info.contact == Contact::wall);
    CHECK(env.state().position.y() == doctest::Approx(11.75).epsilon(0.002));
    env.reset(empty_room({0, 0, 1}, {30, 0, 3}));
    r = fly_until_done(env, {0.f, 0.f, -1.f, 0.f});
    CHECK(r->info.contact == Contact::floor);
    CHECK(env.state().position.z() == doctest::Approx(0.25).epsilon(0.01));
    env.reset(empty_room({0, 0, 7}, {30, 0, 3}));
    r = fly_until_done(env, {0.f, 0.f, 1.f, 0.f});
    CHECK(r->info.contact == Contact::ceiling);
    CHECK(r->reward < -4.f);

    OutdoorNavEnv out;
    Episode e;
    e.world.bounds = {-6.f, 40.f, -10.f, 10.f, 0.f, std::numeric_limits<float>::infinity(), false};
    e.start = {0, -8, 3};
    e.goal = {32, 0, 3};
    const auto& obs = out.reset(std::move(e));
    CHECK(obs.nav[8] == -8.f);  // the global position is observed outdoors
    const OutdoorNavEnv::StepResult* ro = fly_until_done(out, {0.f, -2.f, 0.f, 0.f});
    CHECK(ro->info.contact == Contact::out_of_bounds);
    CHECK(ro->info.collision);
    CHECK(out.state().position.y() == doctest::Approx(-10.0).epsilon(0.002));
}

TEST_CASE("NavEnv: success past x = 32 within 6 m of the goal pays the bonus")
{
    IndoorNavEnv env;
    env.reset(empty_room({27, 2, 3}, {32, 0, 3}));
    double sum = 0;
    const IndoorNavEnv::StepResult* r = nullptr;
    while (!env.done()) sum += (r = &env.step({2.f, -0.5f, 0.f, 0.f}))->reward;
    CHECK(r->info.success);
    CHECK(!r->info.collision);
    CHECK(r->terminated);
    CHECK(env.state().position.x() > 32.0);
    CHECK(env.state().position.x() < 32.3);
    const double d0 = std::hypot(5.0, 2.0);
    CHECK(sum == doctest::Approx(d0 - r->info.distance_to_goal + 20.0).epsilon(1e-5));
    // AvoidBench's formula, by hand: a = goal - start, b = p - goal.
    const Eigen::Vector3d a(5, -2, 0), b = env.state().position - Eigen::Vector3d(32, 0, 3);
    CHECK(r->info.progress == doctest::Approx(1.0 - std::abs(a.dot(b)) / a.squaredNorm()));
    CHECK(r->info.progress > 0.9);
    // Passing x = 32 far from the goal is not a success.
    env.reset(empty_room({27, 8, 3}, {32, 0, 3}));
    for (int i = 0; i < 40; ++i) env.step({2.f, 0.f, 0.f, 0.f});
    CHECK(env.state().position.x() > 33.0);
    CHECK(!env.done());
}

TEST_CASE("NavEnv: on an obstacle-free map the summed rewards equal the distance gained")
{
    IndoorNavEnv env;
    env.reset(empty_room({0, -3, 3}, {32, 4, 3}));
    const double d0 = (env.episode().goal - env.state().position).norm();
    Rng rng(5);
    double sum = 0;
    for (int i = 0; i < 120; ++i) {
        const IndoorNavEnv::Action a{rng.uniform(-1.f, 3.f), rng.uniform(-1.f, 1.f), rng.uniform(-0.3f, 0.3f), rng.uniform(-1.f, 1.f)};
        sum += env.step(a).reward;
        REQUIRE(!env.done());
    }
    const double d1 = (env.episode().goal - env.state().position).norm();
    CHECK(std::abs(d0 - d1) > 1.0);
    CHECK(sum == doctest::Approx(d0 - d1).epsilon(1e-5));
}

TEST_CASE("NavEnv: the time limit truncates")
{
    NavEnvParams p;
    p.time_limit = 1.0;
    IndoorNavEnv env(p);
    env.reset(empty_room({0, 0, 3}, {30, 0, 3}));
    for (int i = 0; i < 9; ++i) CHECK(!env.step({0.f, 0.f, 0.f, 0.f}).truncated);
    const auto& r = env.step({0.f, 0.f, 0.f, 0.f});
    CHECK(r.truncated);
    CHECK(!r.terminated);
    CHECK(r.info.steps == 10);
    CHECK(r.info.time == doctest::Approx(1.0));
    CHECK(std::abs(r.reward) < 1e-3f);
}

TEST_CASE("NavEnv: actions are clipped to the action space")
{
    IndoorNavEnv a, b;
    a.reset(empty_room({0, 0, 3}, {30, 0, 3}));
    b.reset(empty_room({0, 0, 3}, {30, 0, 3}));
    for (int i = 0; i < 10; ++i) {
        a.step({9.f, -9.f, 9.f, -9.f});
        b.step({3.f, -2.f, 1.f, -1.f});
    }
    CHECK(a.state().position == b.state().position);
}

TEST_CASE("NavEnv: the same seed gives identical trajectories, another seed another map")
{
    auto run = [](std::uint64_t seed, std::vector<float>& rewards) {
        IndoorNavEnv env;
        env.reset(seed);
        Rng policy(99);
        for (int i = 0; i < 30 && !env.done(); ++i)
            rewards.push_back(env.step({policy.uniform(0.f, 3.f), policy.uniform(-2.f, 2.f), policy.uniform(-1.f, 1.f),
                                        policy.uniform(-1.f, 1.f)}).reward);
        return std::make_pair(env.state(), std::vector<float>(env.observation().image.begin(), env.observation().image.end()));
    };
    std::vector<float> ra, rb, rc;
    const auto a = run(11, ra), b = run(11, rb), c = run(12, rc);
    CHECK(ra == rb);
    CHECK(a.first.position == b.first.position);
    CHECK(a.first.attitude.coeffs() == b.first.attitude.coeffs());
    CHECK(a.second == b.second);
    IndoorNavEnv e1, e2;
    e1.reset(11);
    e2.reset(12);
    CHECK((e1.episode().world.obstacles.size() != e2.episode().world.obstacles.size() ||
           e1.episode().world.obstacles[0].centre != e2.episode().world.obstacles[0].centre));
}

TEST_CASE("NavEnv: training maps draw the Poisson radius, evaluation maps fix it")
{
    // Mean spacing of the obstacles grows with the radius: evaluation (3 m) is sparser than training (U(1.5, 3)).
    NavEnvParams train = NavEnvParams::indoor(), eval = NavEnvParams::indoor();
    eval.evaluation = true;
    IndoorNavEnv et(train), ee(eval);
    std::size_t nt = 0, ne = 0;
    for (std::uint64_t s = 0; s < 6; ++s) {
        et.reset(s);
        ee.reset(s);
        nt += et.episode().world.obstacles.size();
        ne += ee.episode().world.obstacles.size();
    }
    CHECK(nt > ne);
}

TEST_CASE("NavEnvParams: loaded from JSON, nested flight parameters included, and written back")
{
    const auto p = io::config_from_string<NavEnvParams>(
        R"({"evaluation": true, "time_limit": 40, "spawn_y": [-2, 2],
            "flight": {"multirotor": {"mass": 0.9, "inertia": [0.01, 0.01, 0.02]}, "velocity": {"velocity_gain_xy": 2.5}}})");
    CHECK(p.evaluation);
    CHECK(p.time_limit == 40.0);
    CHECK(p.spawn_y[1] == 2);
    CHECK(p.flight.multirotor.mass == 0.9);
    CHECK(p.flight.multirotor.inertia[2] == 0.02);
    CHECK(p.flight.velocity.velocity_gain_xy == 2.5);
    CHECK(p.flight.body_rate.gains[0] == 16.6);  // untouched defaults stay
    const io::Json j = io::to_json(p);
    CHECK(j["flight"]["multirotor"]["substep"] == 2.5e-3);
    CHECK(io::config_from_string<NavEnvParams>(j.dump()).flight.multirotor.mass == 0.9);
    CHECK_THROWS_AS(io::config_from_string<NavEnvParams>(R"({"flight": {"multirotor": {"mas": 1}}})"), io::Error);
    IndoorNavEnv env(p);
    CHECK(env.max_steps() == 400);
}
