// parallax/sim/body_rate_controller.hpp: collective thrust + body rates -> motor thrusts (Flightmare's
// LowLevelControllerSimple).
//
// tau = J K (w_cmd - w) + w x J w with K = diag(16.6, 16.6, 5.0) (SPEC §5.1), F = m c, then the
// inverse allocation, clipped to the motors' range. The command is clipped first: c to
// [0, 4 T_max / m], rates to the body-rate limit.
//   parallax::sim::BodyRateController rates;
//   Eigen::Vector4d f = rates.motor_thrusts(quad, state, {9.81, Eigen::Vector3d::Zero()});
#pragma once

#include "parallax/sim/multirotor.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>

namespace parallax::sim {

// What a flight controller's inner loop takes: mass-normalised collective thrust along body z
// (m/s^2; 9.81 holds a level hover) and body rates (rad/s).
struct RateCommand {
    double collective_thrust = 0.0;
    Eigen::Vector3d body_rates = Eigen::Vector3d::Zero();
};

struct BodyRateControllerParams {
    std::array<double, 3> gains = {16.6, 16.6, 5.0};  // 1/s: the rate loop's bandwidth per axis

    template <class V>
    void fields(V& v)
    {
        v("gains", gains);
    }
};

class BodyRateController {
public:
    explicit BodyRateController(const BodyRateControllerParams& params = {}) : p_(params) {}
    const BodyRateControllerParams& params() const noexcept { return p_; }

    Eigen::Vector4d motor_thrusts(const Multirotor& quad, const MultirotorState& s, const RateCommand& cmd) const
    {
        const MultirotorParams& q = quad.params();
        const double c = std::clamp(cmd.collective_thrust, 0.0, quad.collective_thrust_max());
        Eigen::Vector3d rates;
        for (int i = 0; i < 3; ++i) rates[i] = std::clamp(cmd.body_rates[i], -q.body_rate_limit[i], q.body_rate_limit[i]);
        const Eigen::Vector3d& J = quad.inertia();
        const Eigen::Vector3d& w = s.body_rates;
        const Eigen::Vector3d gain(p_.gains[0], p_.gains[1], p_.gains[2]);
        const Eigen::Vector3d torque = J.cwiseProduct(gain.cwiseProduct(rates - w)) + w.cross(J.cwiseProduct(w));
        return quad.allocate(q.mass * c, torque);
    }

private:
    BodyRateControllerParams p_;
};

}  // namespace parallax::sim
