// python/src/vision.cpp: parallax.render_stereo (a stereo pair and depth of a generated world),
// parallax.sgm (vision/sgm.hpp) and parallax.ThreadPool (made once, passed to sgm).
#include "bindings.hpp"

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/render/camera.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"
#include "parallax/render/stereo.hpp"
#include "parallax/render/target.hpp"
#include "parallax/vision/color.hpp"
#include "parallax/vision/image.hpp"
#include "parallax/vision/sgm.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>

namespace py = pybind11;

namespace parallax::python {
namespace {

using Bytes = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

py::tuple render_stereo(const std::string& world, std::uint64_t seed, const std::array<double, 3>& position, double yaw,
                        const std::optional<std::array<double, 4>>& quaternion, int width, int height, float hfov_degrees,
                        float baseline, const std::optional<float>& poisson_radius, bool supersample)
{
    if (world != "indoor" && world != "outdoor") throw Error("parallax.render_stereo: world must be 'indoor' or 'outdoor', got '" + world + "'");
    const render::StereoRig rig = render::StereoRig::asymmetric(render::Intrinsics::from_hfov(width, height, hfov_degrees), baseline);
    const Eigen::Vector3f p{float(position[0]), float(position[1]), float(position[2])};
    Eigen::Quaternionf q(Eigen::AngleAxisf(float(yaw), Eigen::Vector3f::UnitZ()));
    if (quaternion) {
        const auto& w = *quaternion;
        q = Eigen::Quaternionf(float(w[0]), float(w[1]), float(w[2]), float(w[3]));
        if (!(q.norm() > 1e-6f)) throw Error("parallax.render_stereo: the quaternion (w, x, y, z) must not be zero");
    }
    render::RenderTarget left(width, height), right(width, height);
    {
        py::gil_scoped_release nogil;
        Rng rng(seed);
        render::World w;
        if (world == "indoor") {
            render::IndoorParams ip;
            if (poisson_radius) ip.poisson_radius = *poisson_radius;
            w = render::make_indoor(ip, rng);
        } else {
            render::OutdoorParams op;
            if (poisson_radius) op.poisson_radius = *poisson_radius;
            w = render::make_outdoor(op, rng);
        }
        render::draw(w.scene, rig.left(q, p), left, {supersample});
        render::draw(w.scene, rig.right(q, p), right, {supersample});
    }
    auto rgb = [](const render::RenderTarget& t) {
        py::array_t<std::uint8_t> a({py::ssize_t(t.height), py::ssize_t(t.width), py::ssize_t(3)});
        std::memcpy(a.mutable_data(), t.rgb.data(), t.rgb.size());
        return a;
    };
    py::array_t<float> depth({py::ssize_t(height), py::ssize_t(width)});
    std::memcpy(depth.mutable_data(), left.depth.data(), left.depth.size() * sizeof(float));
    return py::make_tuple(rgb(left), rgb(right), depth);
}

// (H, W) grey or (H, W, 3) RGB (converted as OpenCV's cvtColor does), as an 8-bit grey image.
vision::Image<std::uint8_t> grey_of(const Bytes& a, const char* which)
{
    if (a.ndim() == 2) return vision::Image<std::uint8_t>(vision::ImageView<const std::uint8_t>(a.data(), std::size_t(a.shape(1)), std::size_t(a.shape(0))));
    if (a.ndim() == 3 && a.shape(2) == 3)
        return vision::rgb_to_grey(vision::ImageView<const std::uint8_t>(a.data(), std::size_t(a.shape(1)), std::size_t(a.shape(0)), 3));
    throw Error(std::string("parallax.sgm: ") + which + " must be (H, W) grey or (H, W, 3) RGB uint8");
}

py::array_t<float> sgm(const Bytes& left, const Bytes& right, int num_disparities, int min_disparity, const std::string& cost,
                       const std::string& paths, int p1, int p2, int uniqueness, int lr_max_diff, bool subpixel, int speckle_window,
                       float speckle_range, ThreadPool* pool)
{
    vision::SgmOptions o;
    o.num_disparities = num_disparities;
    o.min_disparity = min_disparity;
    if (cost == "census") o.cost = vision::SgmCost::census;
    else if (cost == "birchfield_tomasi") o.cost = vision::SgmCost::birchfield_tomasi;
    else throw Error("parallax.sgm: cost must be 'census' or 'birchfield_tomasi', got '" + cost + "'");
    if (paths == "eight") o.paths = vision::SgmPaths::eight;
    else if (paths == "four") o.paths = vision::SgmPaths::four;
    else if (paths == "three_way") o.paths = vision::SgmPaths::three_way;
    else throw Error("parallax.sgm: paths must be 'eight', 'four' or 'three_way', got '" + paths + "'");
    o.p1 = p1;
    o.p2 = p2;
    o.uniqueness = uniqueness;
    o.lr_max_diff = lr_max_diff;
    o.subpixel = subpixel;
    o.speckle_window = speckle_window;
    o.speckle_range = speckle_range;
    const vision::Image<std::uint8_t> l = grey_of(left, "left"), r = grey_of(right, "right");
    vision::StereoSgm matcher(o);
    vision::Image<float> d;
    {
        py::gil_scoped_release nogil;
        matcher.match(l.view(), r.view(), d, pool);
    }
    py::array_t<float> out({py::ssize_t(d.height()), py::ssize_t(d.width())});
    std::memcpy(out.mutable_data(), d.data(), d.size() * sizeof(float));
    return out;
}

}  // namespace

void bind_vision(py::module_& m)
{
    py::class_<ThreadPool>(m, "ThreadPool", "Worker threads, made once and passed to sgm(pool=...); ThreadPool(1) runs inline")
        .def(py::init<std::size_t>(), py::arg("threads") = default_thread_count())
        .def_property_readonly("size", &ThreadPool::size);

    m.attr("INVALID_DISPARITY") = vision::invalid_disparity;

    m.def("render_stereo", &render_stereo, py::kw_only(), py::arg("world") = "indoor", py::arg("seed") = 0,
          py::arg("position") = std::array<double, 3>{-1.8, 0.0, 3.0}, py::arg("yaw") = 0.0, py::arg("quaternion") = py::none(),
          py::arg("width") = 64, py::arg("height") = 64, py::arg("hfov_degrees") = 91.f, py::arg("baseline") = 0.48f,
          py::arg("poisson_radius") = py::none(), py::arg("supersample") = false,
          R"(A stereo pair and the left view's depth of a generated world, as numpy arrays.

world 'indoor' or 'outdoor', generated from `seed` with Poisson radius `poisson_radius` (default:
the evaluation radius, 3 m indoors, 5 m outdoors). The drone body sits at `position` (world frame:
x forward, y left, z up) with attitude `quaternion` (w, x, y, z, world from body) or heading `yaw`;
the thesis's rig looks along body x, left camera at (0.2, 0, 0.3) m, the right one `baseline` m to
its right. Returns (left, right, depth): (H, W, 3) uint8, (H, W, 3) uint8, (H, W) float32 metres
along the optical axis (inf = sky). A left pixel at depth Z shows at x - fx B / Z in the right image,
fx = (W / 2) / tan(hfov / 2).)");

    m.def("sgm", &sgm, py::arg("left"), py::arg("right"), py::kw_only(), py::arg("num_disparities") = 64, py::arg("min_disparity") = 0,
          py::arg("cost") = "census", py::arg("paths") = "eight", py::arg("p1") = 0, py::arg("p2") = 0, py::arg("uniqueness") = 10,
          py::arg("lr_max_diff") = 1, py::arg("subpixel") = true, py::arg("speckle_window") = 50, py::arg("speckle_range") = 1.f,
          py::arg("pool") = nullptr,
          R"(Semi-global matching (Hirschmueller 2008) of a rectified pair: (H, W) float32 disparity of the left view.

left, right: (H, W) grey or (H, W, 3) RGB uint8 of the same size. Left pixel x matches right pixel
x - d; INVALID_DISPARITY (-1) where no match survives (and in the left border of num_disparities
- 1 columns). cost 'census' (9x7) or 'birchfield_tomasi'; paths 'eight', 'four' or 'three_way';
p1, p2 = 0: the cost's defaults; pool: a parallax.ThreadPool, or None to run on this thread.)");
}

}  // namespace parallax::python
