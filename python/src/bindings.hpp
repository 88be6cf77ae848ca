// Shared by the two translation units of the segcat Python module (_segcat): the numpy <-> cv::Mat
// conversions and the config-from-JSON helper. Two units, so the module compiles on both cores.
#pragma once

#include "segcat/config.hpp"
#include "segcat/core.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>

namespace segcat::python {

namespace py = pybind11;

// A numpy array sharing `mat`'s pixels (no copy): the array holds a reference to the Mat's buffer,
// so it stays valid whatever later happens to `mat`. CV_8UC3 gives HxWx3 uint8, single-channel
// types HxW of the same element type.
py::array matToArray(const cv::Mat& mat);

// A cv::Mat over `array`'s memory when its layout allows (rows may be padded; pixels and channels
// must be contiguous), else over a C-contiguous copy; `owner` receives the array whose memory the
// Mat uses, which must outlive it. `what` names the argument in errors: "color", "depth".
cv::Mat arrayToMat(const py::array& array, int type, const std::string& what, py::object& owner);

// `text` parsed; an Error(source, "not valid JSON: ...") when it is not JSON.
nlohmann::json parseJson(const std::string& text, const std::string& source);

// The Config that `json_text` (the JSON of configToJson(), or any part of it) gives; an Error
// naming `source` for unknown keys, wrong types or values out of range.
Config configFromText(const std::string& json_text, const std::string& source);

// A frame as Python sees it: the RgbdFrame plus the numpy arrays its Mats may point into.
struct PyFrame {
  RgbdFrame frame;
  py::object color_owner, depth_owner;
};

// 4x4 float64 numpy array of a pose, None without one; and back (an Error naming `what` for
// anything but None or a finite 4x4 matrix).
py::object poseToArray(const std::optional<Eigen::Isometry3d>& pose);
std::optional<Eigen::Isometry3d> poseFromObject(const py::object& pose, const std::string& what);

// pipeline.cpp: FeatureExtractor, ParticleTracker, Pipeline and its results, templates, learning.
void bindPipeline(py::module_& m);

}  // namespace segcat::python
