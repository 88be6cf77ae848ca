// The segcat Python module's core (_segcat; python/segcat/__init__.py is the public face): errors,
// intrinsics, frames, sources, the parameters' JSON and the Segmenter. pipeline.cpp adds the rest.
#include "bindings.hpp"

#include "segcat/io.hpp"
#include "segcat/output.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/version.hpp"

#include <pybind11/operators.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <memory>

namespace segcat::python {
namespace {

py::dtype dtypeOf(int depth) {
  switch (depth) {
    case CV_8U:
      return py::dtype::of<std::uint8_t>();
    case CV_16U:
      return py::dtype::of<std::uint16_t>();
    case CV_32S:
      return py::dtype::of<std::int32_t>();
    case CV_32F:
      return py::dtype::of<float>();
    case CV_64F:
      return py::dtype::of<double>();
    default:
      throw Error("segcat", "no numpy type for OpenCV depth " + std::to_string(depth));
  }
}

template <class T>
cv::Mat matOver(const py::array& in, int type, const std::string& what, py::object& owner) {
  const int channels = CV_MAT_CN(type);
  auto fits = [&](const py::array& a) {
    if (a.ndim() != (channels == 1 ? 2 : 3)) return false;
    if (channels > 1 && a.shape(2) != channels) return false;
    const auto item = static_cast<py::ssize_t>(sizeof(T));
    if (channels > 1 && (a.strides(2) != item || a.strides(1) != item * channels)) return false;
    if (channels == 1 && a.strides(1) != item) return false;
    return a.strides(0) >= a.shape(1) * item * channels && a.strides(0) % item == 0;
  };
  py::array a = py::array_t<T, py::array::forcecast>::ensure(in);
  if (!a)
    throw Error(what,
                "expected a numpy array of " + std::string(py::str(dtypeOf(CV_MAT_DEPTH(type)))));
  if (a.ndim() != (channels == 1 ? 2 : 3) || (channels > 1 && a.shape(2) != channels)) {
    std::string shape;
    for (py::ssize_t i = 0; i < a.ndim(); ++i) {
      if (i > 0) shape += 'x';
      shape += std::to_string(a.shape(i));
    }
    throw Error(what, std::string("expected an HxW") + (channels > 1 ? "x3" : "") +
                          " array, got shape " + (shape.empty() ? "()" : shape));
  }
  if (!fits(a)) a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  owner = a;
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), type,
                 const_cast<void*>(a.data()), static_cast<std::size_t>(a.strides(0)));
}

PyFrame makeFrame(const py::array& color, const py::array& depth, std::optional<Intrinsics> k,
                  const py::object& pose, double timestamp, const std::string& name, int index) {
  PyFrame f;
  f.frame.color = arrayToMat(color, CV_8UC3, "color", f.color_owner);
  f.frame.depth = arrayToMat(depth, CV_32F, "depth", f.depth_owner);
  if (f.frame.color.size() != f.frame.depth.size()) {
    throw Error("depth", "size " + std::to_string(f.frame.depth.cols) + "x" +
                             std::to_string(f.frame.depth.rows) + " differs from the colour's " +
                             std::to_string(f.frame.color.cols) + "x" +
                             std::to_string(f.frame.color.rows));
  }
  if (k) {
    f.frame.intrinsics = *k;
  } else {  // the PrimeSense default at this resolution, as the readers without intrinsics
    f.frame.intrinsics = Intrinsics{}.scaled(f.frame.color.cols, f.frame.color.rows);
  }
  f.frame.world_from_camera = poseFromObject(pose, "pose");
  f.frame.timestamp = timestamp;
  f.frame.name = name;
  f.frame.index = index;
  return f;
}

// A number flag of segcat.open() checked as the CLI checks it.
void requireRange(double v, double min, double max, const char* flag) {
  if (!std::isfinite(v) || v < min || v > max) {
    char text[96];
    std::snprintf(text, sizeof text, "must be in %.10g..%.10g, got %.10g", min, max, v);
    throw Error(flag, text);
  }
}

// A source iterated from Python; each frame gets its own buffers, so arrays handed out earlier are
// never overwritten.
class PySource {
 public:
  explicit PySource(std::unique_ptr<FrameSource> source) : source_(std::move(source)) {}
  PyFrame next() {
    PyFrame f;
    bool more = false;
    {
      py::gil_scoped_release release;
      more = source_->next(f.frame);
    }
    if (!more) throw py::stop_iteration();
    return f;
  }
  FrameSource& source() { return *source_; }

 private:
  std::unique_ptr<FrameSource> source_;
};

class PySegmenter {
 public:
  explicit PySegmenter(const std::string& params_json)
      : segmenter_(
            configFromText("{\"segmenter\": " + params_json + "}", "SegmenterParams").segmenter) {}
  py::array segment(const PyFrame& frame) {
    Segmentation out;  // fresh each call: the returned array owns its labels
    {
      py::gil_scoped_release release;
      segmenter_.segment(frame.frame, out);
    }
    segments_ = out.segments;
    return matToArray(out.labels);
  }
  py::list segments() const {
    py::list list;
    for (std::size_t i = 0; i < segments_.size(); ++i) {
      const SegmentInfo& s = segments_[i];
      py::dict d;
      d["label"] = i + 1;
      d["pixels"] = s.pixels;
      d["bbox"] = py::make_tuple(s.bbox.x, s.bbox.y, s.bbox.width, s.bbox.height);
      d["touches_border"] = s.touches_border;
      d["occluded"] = s.occluded;
      list.append(d);
    }
    return list;
  }
  // Through configToJson, so that the numbers read as `segcat config` prints them.
  std::string paramsJson() const {
    Config config;
    config.segmenter = segmenter_.params();
    return configToJson(config)["segmenter"].dump();
  }

 private:
  Segmenter segmenter_;
  std::vector<SegmentInfo> segments_;
};

}  // namespace

py::array matToArray(const cv::Mat& mat) {
  auto* keep = new cv::Mat(mat);  // shares the buffer's reference count
  py::capsule owner(keep, [](void* p) { delete static_cast<cv::Mat*>(p); });
  const auto elem = static_cast<py::ssize_t>(mat.elemSize1());
  const auto step = static_cast<py::ssize_t>(mat.step[0]);
  if (mat.channels() == 1) {
    return py::array(dtypeOf(mat.depth()), {mat.rows, mat.cols}, {step, elem}, mat.data, owner);
  }
  const py::ssize_t cn = mat.channels();
  return py::array(dtypeOf(mat.depth()),
                   {static_cast<py::ssize_t>(mat.rows), static_cast<py::ssize_t>(mat.cols), cn},
                   {step, elem * cn, elem}, mat.data, owner);
}

cv::Mat arrayToMat(const py::array& array, int type, const std::string& what, py::object& owner) {
  switch (CV_MAT_DEPTH(type)) {
    case CV_8U:
      return matOver<std::uint8_t>(array, type, what, owner);
    case CV_32S:
      return matOver<std::int32_t>(array, type, what, owner);
    case CV_32F:
      return matOver<float>(array, type, what, owner);
    default:
      throw Error(what, "unsupported image type");
  }
}

nlohmann::json parseJson(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(source, std::string("not valid JSON: ") + e.what());
  }
}

Config configFromText(const std::string& json_text, const std::string& source) {
  // Python's Config holds the map as the user set it: it replaces the default map.
  return configFromJson(parseJson(json_text, source), source, MapValues::replace);
}

std::optional<Eigen::Isometry3d> poseFromObject(const py::object& pose, const std::string& what) {
  if (pose.is_none()) return std::nullopt;
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(pose);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4) {
    throw Error(what, "expected a 4x4 world-from-camera matrix or None");
  }
  Eigen::Isometry3d p;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) p.matrix()(r, c) = a.at(r, c);
  }
  if (!p.matrix().allFinite()) throw Error(what, "the matrix has a NaN or infinite entry");
  return p;
}

py::object poseToArray(const std::optional<Eigen::Isometry3d>& pose) {
  if (!pose) return py::none();
  py::array_t<double> a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = pose->matrix()(r, c);
  }
  return a;
}

}  // namespace segcat::python

namespace {

using namespace segcat;
using namespace segcat::python;

void bindCore(py::module_& m) {
  static py::exception<Error> error_type(m, "Error", PyExc_RuntimeError);
  error_type.doc() =
      "Every failure on bad input: str(e) is the one-line 'FILE: reason' message, e.file the "
      "file (or argument) it concerns and e.reason the reason.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      py::object instance = py::reinterpret_borrow<py::object>(error_type)(py::str(e.what()));
      instance.attr("file") = e.file();
      instance.attr("reason") = e.reason();
      PyErr_SetObject(error_type.ptr(), instance.ptr());
    }
  });

  m.attr("__version__") = kVersion;

  py::class_<Intrinsics>(m, "Intrinsics",
                         "Pinhole intrinsics of the registered colour/depth image, pixels "
                         "(x right, y down, z forward).")
      .def(py::init([](double fx, double fy, double cx, double cy, int width, int height) {
             return Intrinsics{fx, fy, cx, cy, width, height};
           }),
           py::arg("fx") = 525.0, py::arg("fy") = 525.0, py::arg("cx") = 319.5,
           py::arg("cy") = 239.5, py::arg("width") = 640, py::arg("height") = 480,
           "Intrinsics(fx, fy, cx, cy, width, height); the defaults are the PrimeSense camera's.")
      .def_readwrite("fx", &Intrinsics::fx, "focal length x, px")
      .def_readwrite("fy", &Intrinsics::fy, "focal length y, px")
      .def_readwrite("cx", &Intrinsics::cx, "principal point x, px")
      .def_readwrite("cy", &Intrinsics::cy, "principal point y, px")
      .def_readwrite("width", &Intrinsics::width, "image width, px")
      .def_readwrite("height", &Intrinsics::height, "image height, px")
      .def("scaled", &Intrinsics::scaled, py::arg("width"), py::arg("height"),
           "The same camera at another resolution.")
      .def(py::self == py::self)
      .def("__repr__", [](const Intrinsics& k) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "Intrinsics(fx=%.10g, fy=%.10g, cx=%.10g, cy=%.10g, width=%d, height=%d)",
                      k.fx, k.fy, k.cx, k.cy, k.width, k.height);
        return std::string(text);
      });

  py::class_<PyFrame>(m, "Frame",
                      "One registered RGB-D frame: color HxWx3 uint8 BGR, depth HxW float32 "
                      "metres (0 = no reading), intrinsics, pose (4x4 world-from-camera or "
                      "None), timestamp (s), name and index in its stream.")
      .def(py::init(&makeFrame), py::arg("color"), py::arg("depth"),
           py::arg("intrinsics") = py::none(), py::arg("pose") = py::none(),
           py::arg("timestamp") = 0.0, py::arg("name") = "", py::arg("index") = 0,
           "Frame(color, depth, intrinsics=None, pose=None, timestamp=0.0, name='', index=0): "
           "a frame over the given arrays, without a copy when color is uint8 HxWx3 and depth "
           "float32 HxW with contiguous pixels (else converted). Intrinsics default to the "
           "PrimeSense camera scaled to the image size.")
      .def_property_readonly(
          "color",
          [](const PyFrame& f) -> py::object {
            if (f.color_owner) return f.color_owner;
            return matToArray(f.frame.color);
          },
          "Colour image, HxWx3 uint8, BGR.")
      .def_property_readonly(
          "depth",
          [](const PyFrame& f) -> py::object {
            if (f.depth_owner) return f.depth_owner;
            return matToArray(f.frame.depth);
          },
          "Depth image, HxW float32, metres; 0 where there is no reading.")
      .def_property(
          "intrinsics", [](const PyFrame& f) { return f.frame.intrinsics; },
          [](PyFrame& f, const Intrinsics& k) { f.frame.intrinsics = k; },
          "The camera's Intrinsics.")
      .def_property(
          "pose", [](const PyFrame& f) { return poseToArray(f.frame.world_from_camera); },
          [](PyFrame& f, const py::object& pose) {
            f.frame.world_from_camera = poseFromObject(pose, "pose");
          },
          "World-from-camera pose as a 4x4 float64 array (metres), None when unknown.")
      .def_property(
          "timestamp", [](const PyFrame& f) { return f.frame.timestamp; },
          [](PyFrame& f, double t) { f.frame.timestamp = t; }, "Seconds.")
      .def_property_readonly(
          "name", [](const PyFrame& f) { return f.frame.name; }, "e.g. the colour file's stem.")
      .def_property_readonly(
          "index", [](const PyFrame& f) { return f.frame.index; },
          "Position in the underlying stream.")
      .def("__repr__", [](const PyFrame& f) {
        return "<segcat.Frame " + std::to_string(f.frame.index) + " '" + f.frame.name + "' " +
               std::to_string(f.frame.color.cols) + "x" + std::to_string(f.frame.color.rows) +
               (f.frame.world_from_camera ? " with pose>" : ">");
      });

  py::class_<PySource>(m, "Source",
                       "A stream of frames opened by segcat.open(); iterate it for Frames.")
      .def(
          "__iter__", [](PySource& s) -> PySource& { return s; }, "The source itself.")
      .def("__next__", &PySource::next, "The next Frame (read without holding the GIL).")
      .def(
          "__len__",
          [](PySource& s) {
            const auto n = s.source().size();
            if (!n) throw py::type_error("the number of frames of this source is not known");
            return *n;
          },
          "Frames still to come from the start, when known in advance.")
      .def_property_readonly(
          "size", [](PySource& s) { return s.source().size(); },
          "Frames still to come from the start, None when not known.")
      .def_property_readonly(
          "name", [](PySource& s) { return s.source().name(); }, "The path or device URI.")
      .def_property_readonly(
          "format", [](PySource& s) { return s.source().format(); },
          "The detected format: tum, 7scenes, pattern, pcd, openni2.")
      .def_property_readonly(
          "warnings", [](PySource& s) { return s.source().warnings(); },
          "Every warning raised so far while opening or reading.")
      .def_property_readonly(
          "intrinsics_origin", [](PySource& s) { return s.source().intrinsicsOrigin(); },
          "Where the frames' intrinsics come from.");

  m.def(
      "open",
      [](const std::filesystem::path& path, const std::string& format,
         std::optional<double> depth_scale, std::optional<std::array<double, 4>> intrinsics,
         const std::string& intrinsics_file, const std::string& color, const std::string& depth,
         const std::string& poses, const std::string& depth_encoding,
         const std::optional<std::string>& color_topic,
         const std::optional<std::string>& depth_topic,
         const std::optional<std::string>& info_topic, const std::string& pose_topic,
         const std::string& pose_frames, int start, int count, int step) {
        SourceOptions o;
        o.format = format;
        if (depth_scale) {
          if (!std::isfinite(*depth_scale) || *depth_scale <= 0) {
            throw Error("depth_scale", "must be positive, got " + std::to_string(*depth_scale));
          }
          o.depth_scale = depth_scale;
        }
        if (intrinsics) {
          for (double v : *intrinsics) {
            if (!std::isfinite(v)) throw Error("intrinsics", "fx, fy, cx, cy must be finite");
          }
          if ((*intrinsics)[0] <= 0 || (*intrinsics)[1] <= 0) {
            throw Error("intrinsics", "focal lengths must be positive");
          }
          o.intrinsics = intrinsics;
        }
        o.intrinsics_file = intrinsics_file;
        o.color_pattern = color;
        o.depth_pattern = depth;
        o.poses_file = poses;
        o.depth_encoding = depth_encoding;
        if (color_topic) o.color_topic = *color_topic;
        if (depth_topic) o.depth_topic = *depth_topic;
        if (info_topic) o.info_topic = *info_topic;
        o.pose_topic = pose_topic;
        o.pose_frames = pose_frames;
        requireRange(start, 0, 1 << 30, "start");
        requireRange(count, -1, 1 << 30, "count");
        requireRange(step, 1, 1 << 30, "step");
        o.start = start;
        o.count = count;
        o.step = step;
        std::unique_ptr<FrameSource> source;
        {
          py::gil_scoped_release release;
          source = openSource(path.string(), o);
        }
        return PySource(std::move(source));
      },
      py::arg("path"), py::kw_only(), py::arg("format") = "", py::arg("depth_scale") = py::none(),
      py::arg("intrinsics") = py::none(), py::arg("intrinsics_file") = "", py::arg("color") = "",
      py::arg("depth") = "", py::arg("poses") = "", py::arg("depth_encoding") = "",
      py::arg("color_topic") = py::none(), py::arg("depth_topic") = py::none(),
      py::arg("info_topic") = py::none(), py::arg("pose_topic") = "", py::arg("pose_frames") = "",
      py::arg("start") = 0, py::arg("count") = -1, py::arg("step") = 1,
      "open(path, **reader_flags) -> Source: a recording (TUM or 7-Scenes folder, pattern "
      "folder, .pcd, ROS 1 .bag, openni2://) as an iterable of Frames. The keyword arguments are "
      "the CLI's reader flags: format (tum|7scenes|pattern|pcd|rosbag|openni2, default detected), "
      "depth_scale "
      "(raw units per metre), intrinsics ((fx, fy, cx, cy), overriding the reader's), "
      "intrinsics_file, color and depth (image patterns like 'raw_imgs/%04d_rgb_raw.jpg'), poses "
      "(TUM trajectory file), depth_encoding (nyu-raw|sun), color_topic, depth_topic, "
      "info_topic (ROS bag topics; default /camera/rgb/image_color, /camera/depth/image, "
      "/camera/rgb/camera_info), pose_topic (PoseStamped or tf), pose_frames ('PARENT,CHILD' "
      "for tf), start, count (-1 = all), step. "
      "Raises segcat.Error when the input cannot be read.");

  m.def(
      "read_label_image",
      [](const std::filesystem::path& path) { return matToArray(readLabelImage(path)); },
      py::arg("path"),
      "The 16-bit label or object PNG that segcat writes (labels/, objects/) as an HxW int32 "
      "array.");

  m.def(
      "_default_config_json", [] { return configToJson(Config{}).dump(); },
      "Every parameter with its default, as `segcat config` prints it (JSON text).");
  m.def(
      "_load_config_json",
      [](const std::filesystem::path& path) {
        return configToJson(loadConfig(path.string())).dump();
      },
      py::arg("path"), "A config file's parameters, completed with the defaults (JSON text).");
  m.def(
      "_check_config_json",
      [](const std::string& text, const std::string& source) {
        return configToJson(configFromText(text, source)).dump();
      },
      py::arg("text"), py::arg("source"),
      "The complete config that JSON text gives; raises segcat.Error naming `source` on unknown "
      "keys, wrong types or out-of-range values.");
  m.def(
      "_parameter_ranges_json", [] { return parameterRanges().dump(); },
      "The valid [min, max] of every numeric parameter (JSON text), as `segcat config --ranges`.");

  py::class_<PySegmenter>(m, "Segmenter",
                          "The thesis segmenter (segcat.Segmenter(params=None) wraps this).")
      .def(py::init<const std::string&>(), py::arg("params_json"),
           "Segmenter from SegmenterParams as JSON text (missing fields take the defaults).")
      .def("segment", &PySegmenter::segment, py::arg("frame"),
           "segment(frame) -> HxW int32 label image: labels 1..S, 0 = no depth; the labels that "
           "`segcat segment` writes to labels/. Runs without holding the GIL.")
      .def_property_readonly("segments", &PySegmenter::segments,
                             "The last segment() call's segments: dicts with label, pixels, bbox "
                             "(x, y, w, h), touches_border and occluded.")
      .def("_params_json", &PySegmenter::paramsJson, "The parameters in use, as JSON text.");
}

}  // namespace

PYBIND11_MODULE(_segcat, m) {
  m.doc() =
      "segcat's C++ core: RGB-D segmentation, tracking and object recognition (import segcat "
      "for the documented API).";
  bindCore(m);
  bindPipeline(m);
}
