// parallax/sim/flight_stack.hpp: the whole vehicle: velocity controller -> body-rate controller -> dynamics.
//
// One object per drone (the velocity controller holds its reference). Every sub-step runs the
// full cascade, so the controllers see the state at 400 Hz with the default 2.5 ms sub-step, as an
// autopilot on ground-truth odometry does (SPEC §5.2: it runs on every state callback).
//   parallax::sim::FlightStack drone; auto s = drone.multirotor().hover_state({0, 0, 3}); drone.reset(s);
//   drone.fly(s, {{1.0, 0.0, 0.0}, 0.0}, 0.1);   // 0.1 s at 1 m/s forward
#pragma once

#include "parallax/sim/body_rate_controller.hpp"
#include "parallax/sim/multirotor.hpp"
#include "parallax/sim/velocity_controller.hpp"

namespace parallax::sim {

struct FlightStackParams {
    MultirotorParams multirotor;
    BodyRateControllerParams body_rate;
    VelocityControllerParams velocity;

    template <class V>
    void fields(V& v)
    {
        v("multirotor", multirotor);
        v("body_rate", body_rate);
        v("velocity", velocity);
    }
};

class FlightStack {
public:
    explicit FlightStack(const FlightStackParams& params = {})
        : quad_(params.multirotor), rates_(params.body_rate), velocity_(params.velocity) {}

    const Multirotor& multirotor() const noexcept { return quad_; }
    const BodyRateController& body_rate_controller() const noexcept { return rates_; }
    const VelocityController& velocity_controller() const noexcept { return velocity_; }

    void reset(const MultirotorState& s) { velocity_.reset(s); }

    // Track a velocity command for `duration` seconds.
    void fly(MultirotorState& s, const VelocityCommand& cmd, double duration)
    {
        const int n = quad_.substeps_for(duration);
        const double dt = duration / n;
        for (int i = 0; i < n; ++i) {
            const RateCommand r = velocity_.update(quad_, s, cmd, dt);
            quad_.substep(s, rates_.motor_thrusts(quad_, s, r), dt);
        }
    }
    // Track thrust and body rates directly (the velocity controller's reference is left alone).
    void fly(MultirotorState& s, const RateCommand& cmd, double duration) const
    {
        const int n = quad_.substeps_for(duration);
        const double dt = duration / n;
        for (int i = 0; i < n; ++i) quad_.substep(s, rates_.motor_thrusts(quad_, s, cmd), dt);
    }

private:
    Multirotor quad_;
    BodyRateController rates_;
    VelocityController velocity_;
};

}  // namespace parallax::sim
