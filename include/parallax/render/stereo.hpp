// parallax/render/stereo.hpp: a rectified stereo pair mounted on a body, and its ground truth.
//
// Both eyes share intrinsics and orientation; the right eye sits `baseline` metres along the
// camera's right axis from the left one, so a left pixel (u, v) at depth Z appears at (u - d, v) in
// the right image with d = fx B / Z. Body frame x forward, y left, z up; by default the cameras
// look along body x. Thesis rig (SPEC Decision 12): left at (0.2, 0, 0.3), right 0.48 m to its
// right; symmetric rigs (Table IX) put the eyes at +-B/2 about a centre.
//   auto rig = parallax::render::StereoRig::asymmetric(parallax::render::Intrinsics::from_hfov(64, 64, 91.f));
//   auto [left, right] = rig.cameras(body_rotation, body_position);
#pragma once

#include "parallax/config.hpp"
#include "parallax/render/camera.hpp"
#include "parallax/render/target.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <utility>
#include <vector>

namespace parallax::render {

struct StereoRig {
    Intrinsics intrinsics = Intrinsics::from_hfov(64, 64, 91.f);
    Eigen::Vector3f left_mount{0.2f, 0.f, 0.3f};  // left optical centre, body frame
    float baseline = 0.48f;                       // metres, left to right along the camera's right axis
    // Orientation of the cameras relative to looking straight along body x (e.g. a downward pitch).
    Eigen::Matrix3f mount_rotation = Eigen::Matrix3f::Identity();
    float near = 0.05f;

    // Optical axes (right, down, forward) in the body frame when looking along body x.
    static Eigen::Matrix3f body_from_optical()
    {
        Eigen::Matrix3f m;
        m.col(0) = -Eigen::Vector3f::UnitY();  // right
        m.col(1) = -Eigen::Vector3f::UnitZ();  // down
        m.col(2) = Eigen::Vector3f::UnitX();   // forward
        return m;
    }

    // Left eye at `left_mount`, right eye `baseline` to its right (the thesis's asymmetric rig).
    static StereoRig asymmetric(const Intrinsics& k, float baseline = 0.48f,
                                const Eigen::Vector3f& left_mount = Eigen::Vector3f(0.2f, 0.f, 0.3f))
    {
        PARALLAX_ASSERT(baseline > 0.f, "parallax::render::StereoRig: the baseline must be positive");
        StereoRig r;
        r.intrinsics = k;
        r.left_mount = left_mount;
        r.baseline = baseline;
        return r;
    }
    // Eyes at +-baseline/2 about `centre` (AvoidBench's default rig: 0.12 m).
    static StereoRig symmetric(const Intrinsics& k, float baseline = 0.12f,
                               const Eigen::Vector3f& centre = Eigen::Vector3f(0.2f, 0.f, 0.3f),
                               const Eigen::Matrix3f& mount_rotation = Eigen::Matrix3f::Identity())
    {
        PARALLAX_ASSERT(baseline > 0.f, "parallax::render::StereoRig: the baseline must be positive");
        StereoRig r;
        r.intrinsics = k;
        r.mount_rotation = mount_rotation;
        r.baseline = baseline;
        r.left_mount = centre - 0.5f * baseline * r.body_from_camera().col(0);
        return r;
    }

    Eigen::Matrix3f body_from_camera() const { return mount_rotation * body_from_optical(); }
    Eigen::Vector3f right_mount() const { return left_mount + baseline * body_from_camera().col(0); }

    Camera left(const Eigen::Quaternionf& world_from_body, const Eigen::Vector3f& body_position) const
    {
        return eye(world_from_body, body_position, left_mount);
    }
    Camera right(const Eigen::Quaternionf& world_from_body, const Eigen::Vector3f& body_position) const
    {
        return eye(world_from_body, body_position, right_mount());
    }
    std::pair<Camera, Camera> cameras(const Eigen::Quaternionf& world_from_body, const Eigen::Vector3f& body_position) const
    {
        return {left(world_from_body, body_position), right(world_from_body, body_position)};
    }

    // Disparity in pixels of a left-view point at `depth` metres (0 for infinity).
    float disparity(float depth) const noexcept { return std::isfinite(depth) && depth > 0.f ? intrinsics.fx * baseline / depth : 0.f; }
    // Ground-truth disparity of the left view from its depth map, (H, W), 0 where only sky is seen.
    void disparity_map(const RenderTarget& left_view, std::vector<float>& out) const
    {
        out.resize(left_view.depth.size());
        for (std::size_t i = 0; i < out.size(); ++i) out[i] = disparity(left_view.depth[i]);
    }

private:
    Camera eye(const Eigen::Quaternionf& q, const Eigen::Vector3f& p, const Eigen::Vector3f& mount) const
    {
        Camera c;
        c.intrinsics = intrinsics;
        c.near = near;
        const Eigen::Matrix3f r = q.normalized().toRotationMatrix();
        c.rotation = r * body_from_camera();
        c.position = p + r * mount;
        return c;
    }
};

}  // namespace parallax::render
