// Scene model: categories, ids, the JSON scene format and the parameters' JSON.
#include "segcat/synth.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>

namespace segcat::synth {

// The macro defines *inline* functions, which are not emitted for the other translation units
// that call the declarations in synth.hpp; so it goes in its own namespace and the declared
// functions forward to it.
namespace json_impl {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(
    SensorParams, enabled, depth_noise, noise_a, noise_b, noise_z0, noise_angle, quantisation,
    disparity_step, disparity_focal, disparity_baseline, range_limits, min_range, max_range,
    grazing_dropout, max_incidence_deg, material_dropout, dark_dropout, shiny_dropout,
    shiny_mirror_deg, projector_shadow, projector_offset, colour_noise, colour_read_sigma,
    colour_shot_gain, exposure_change, exposure_sigma, exposure_period)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(PathParams, fps, robot_speed, height_min,
                                                height_max, pan_amplitude_deg, pan_period, tilt_deg,
                                                tilt_amplitude_deg, tilt_period, handheld_speed,
                                                handheld_wobble, handheld_turn_deg, orbit_period)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SynthParams, fx, fy, cx, cy, width, height, shading,
                                                sensor, path)
}  // namespace json_impl

void to_json(nlohmann::json& j, const SensorParams& p) {
  json_impl::to_json(j, p);
}
void from_json(const nlohmann::json& j, SensorParams& p) {
  json_impl::from_json(j, p);
}
void to_json(nlohmann::json& j, const PathParams& p) {
  json_impl::to_json(j, p);
}
void from_json(const nlohmann::json& j, PathParams& p) {
  json_impl::from_json(j, p);
}
void to_json(nlohmann::json& j, const SynthParams& p) {
  json_impl::to_json(j, p);
}
void from_json(const nlohmann::json& j, SynthParams& p) {
  json_impl::from_json(j, p);
}

void SynthParams::setResolution(int new_width, int new_height) {
  const Intrinsics k = intrinsics().scaled(new_width, new_height);
  fx = k.fx;
  fy = k.fy;
  cx = k.cx;
  cy = k.cy;
  width = new_width;
  height = new_height;
}

namespace {
constexpr std::array<const char*, kCategoryCount> kCategoryNames = {
    "background", "door", "file_cabinet", "chair", "refrigerator", "paper", "table", "distractor"};
constexpr std::array<const char*, 3> kPrimitiveNames = {"box", "cylinder", "plane"};
constexpr std::array<const char*, 7> kTextureNames = {"none", "wood",   "tiles",  "carpet",
                                                      "text", "poster", "speckle"};

void updateBounds(SceneObject& object) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Part& part : object.parts) {
    Eigen::Vector3d half = 0.5 * part.size;
    if (part.primitive == Primitive::cylinder) half.y() = half.x();
    if (part.primitive == Primitive::plane) half.z() = 0;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d local((corner & 1) ? half.x() : -half.x(),
                                  (corner & 2) ? half.y() : -half.y(),
                                  (corner & 4) ? half.z() : -half.z());
      const Eigen::Vector3d p = part.object_from_part * local;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  if (object.parts.empty()) lo = hi = Eigen::Vector3d::Zero();
  object.bbox_min = lo;
  object.bbox_max = hi;
}

// ---- JSON helpers: every failure names the JSON path of the field.

nlohmann::json vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

nlohmann::json poseJson(const Eigen::Isometry3d& pose, nlohmann::json& out) {
  const Eigen::Quaterniond q(pose.rotation());
  out["position"] = vec(pose.translation());
  out["rotation"] = {q.x(), q.y(), q.z(), q.w()};
  return out;
}

struct Reader {
  std::string source;

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(source, where + ": " + what);
  }
  const nlohmann::json& field(const nlohmann::json& j, const std::string& where,
                              const char* key) const {
    if (!j.is_object()) fail(where, "must be a JSON object");
    if (!j.contains(key)) fail(where, std::string("missing '") + key + "'");
    return j.at(key);
  }
  double number(const nlohmann::json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, std::string("must be a number, got ") + j.type_name());
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "must be finite");
    return v;
  }
  double number(const nlohmann::json& obj, const std::string& where, const char* key,
                double fallback) const {
    if (!obj.contains(key)) return fallback;
    return number(obj.at(key), where + "." + key);
  }
  bool boolean(const nlohmann::json& obj, const std::string& where, const char* key,
               bool fallback) const {
    if (!obj.contains(key)) return fallback;
    if (!obj.at(key).is_boolean()) fail(where + "." + key, "must be true or false");
    return obj.at(key).get<bool>();
  }
  std::string string(const nlohmann::json& obj, const std::string& where, const char* key,
                     const std::string& fallback) const {
    if (!obj.contains(key)) return fallback;
    if (!obj.at(key).is_string()) fail(where + "." + key, "must be a string");
    return obj.at(key).get<std::string>();
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vector(const nlohmann::json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != N) {
      fail(where, "must be an array of " + std::to_string(N) + " numbers");
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = number(j[i], where + "[" + std::to_string(i) + "]");
    return v;
  }
  Eigen::Isometry3d pose(const nlohmann::json& obj, const std::string& where) const {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    if (obj.contains("position"))
      pose.translation() = vector<3>(obj.at("position"), where + ".position");
    if (obj.contains("rotation")) {
      const Eigen::Vector4d q = vector<4>(obj.at("rotation"), where + ".rotation");
      if (q.norm() < 1e-9) fail(where + ".rotation", "quaternion [x, y, z, w] must not be zero");
      pose.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
    } else if (obj.contains("yaw_deg")) {
      const double yaw = number(obj.at("yaw_deg"), where + ".yaw_deg") * M_PI / 180.0;
      pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    return pose;
  }
  template <std::size_t N>
  int name(const nlohmann::json& obj, const std::string& where, const char* key,
           const std::array<const char*, N>& names, int fallback) const {
    if (!obj.contains(key)) return fallback;
    const std::string s = string(obj, where, key, "");
    for (std::size_t i = 0; i < N; ++i) {
      if (s == names[i]) return static_cast<int>(i);
    }
    std::string known;
    for (const char* n : names) known += std::string(known.empty() ? "" : ", ") + n;
    fail(where + "." + key, "unknown '" + s + "' (known: " + known + ")");
  }
  int id(const nlohmann::json& obj, const std::string& where, const char* key) const {
    if (!obj.contains(key)) return 0;
    const double v = number(obj.at(key), where + "." + key);
    if (v != std::floor(v) || v < 0 || v > 65535) {
      fail(where + "." + key, "must be an integer in 0..65535");
    }
    return static_cast<int>(v);
  }
};

}  // namespace

const char* categoryName(int category) {
  if (category < 0 || category >= kCategoryCount) return "unknown";
  return kCategoryNames[static_cast<std::size_t>(category)];
}

int categoryFromName(const std::string& name) {
  for (int i = 0; i < kCategoryCount; ++i) {
    if (name == kCategoryNames[static_cast<std::size_t>(i)]) return i;
  }
  return -1;
}

SceneObject& Scene::add(SceneObject object) {
  int max_instance = 0, max_part = 0;
  for (const SceneObject& o : objects) {
    max_instance = std::max(max_instance, o.instance_id);
    for (const Part& p : o.parts) max_part = std::max(max_part, p.part_id);
  }
  if (object.instance_id == 0) object.instance_id = max_instance + 1;
  for (Part& p : object.parts) {
    if (p.part_id == 0) p.part_id = ++max_part;
  }
  updateBounds(object);
  objects.push_back(std::move(object));
  return objects.back();
}

void Scene::finalize(const std::string& source) {
  std::set<int> instances, parts;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    SceneObject& o = objects[i];
    const std::string where = "objects[" + std::to_string(i) + "]";
    if (o.instance_id < 1 || o.instance_id > 65535) {
      throw Error(source, where + ": instance id must be in 1..65535");
    }
    if (!instances.insert(o.instance_id).second) {
      throw Error(source, where + ": duplicate instance id " + std::to_string(o.instance_id));
    }
    if (o.category < 0 || o.category >= kCategoryCount) {
      throw Error(source, where + ": category id out of range");
    }
    for (std::size_t k = 0; k < o.parts.size(); ++k) {
      const Part& p = o.parts[k];
      const std::string pw = where + ".parts[" + std::to_string(k) + "]";
      if (p.part_id < 1 || p.part_id > 65535)
        throw Error(source, pw + ": part id must be in 1..65535");
      if (!parts.insert(p.part_id).second) {
        throw Error(source, pw + ": duplicate part id " + std::to_string(p.part_id));
      }
      if (!(p.size.minCoeff() >= 0) ||
          (p.primitive != Primitive::plane && !(p.size.x() > 0 && p.size.z() > 0)) ||
          !(p.size.x() > 0 && p.size.y() >= 0)) {
        throw Error(source, pw + ": size must be positive");
      }
    }
    updateBounds(o);
  }
}

const SceneObject* Scene::findInstance(int instance_id) const {
  for (const SceneObject& o : objects) {
    if (o.instance_id == instance_id) return &o;
  }
  return nullptr;
}

nlohmann::json sceneToJson(const Scene& scene) {
  nlohmann::json j;
  j["format"] = "segcat-scene";
  j["version"] = 1;
  j["name"] = scene.name;
  j["seed"] = scene.seed;
  j["ambient"] = scene.ambient;
  j["lights"] = nlohmann::json::array();
  for (const PointLight& l : scene.lights) {
    j["lights"].push_back(
        {{"position", vec(l.position)}, {"intensity", l.intensity}, {"falloff", l.falloff}});
  }
  nlohmann::json cam;
  cam["default_path"] = scene.rig.default_path;
  cam["route"] = nlohmann::json::array();
  for (const auto& w : scene.rig.route) cam["route"].push_back({w.x(), w.y()});
  cam["target"] = vec(scene.rig.target);
  cam["orbit_radius"] = scene.rig.orbit_radius;
  cam["orbit_height"] = scene.rig.orbit_height;
  cam["static_eye"] = vec(scene.rig.static_eye);
  j["camera"] = cam;
  j["objects"] = nlohmann::json::array();
  for (const SceneObject& o : scene.objects) {
    nlohmann::json jo;
    jo["instance"] = o.instance_id;
    jo["category"] = categoryName(o.category);
    jo["category_id"] = o.category;
    jo["name"] = o.name;
    poseJson(o.world_from_object, jo);
    jo["size"] = vec(o.size());
    jo["bbox_min"] = vec(o.bbox_min);
    jo["bbox_max"] = vec(o.bbox_max);
    jo["parts"] = nlohmann::json::array();
    for (const Part& p : o.parts) {
      nlohmann::json jp;
      jp["part"] = p.part_id;
      jp["name"] = p.name;
      jp["primitive"] = kPrimitiveNames[static_cast<std::size_t>(p.primitive)];
      poseJson(p.object_from_part, jp);
      jp["size"] = vec(p.size);
      jp["rgb"] = {p.rgb[0], p.rgb[1], p.rgb[2]};
      jp["texture"] = kTextureNames[static_cast<std::size_t>(p.texture)];
      jp["dark"] = p.dark;
      jp["shiny"] = p.shiny;
      jo["parts"].push_back(jp);
    }
    j["objects"].push_back(jo);
  }
  return j;
}

Scene sceneFromJson(const nlohmann::json& j, const std::string& source) {
  const Reader r{source};
  if (!j.is_object()) r.fail("scene", "must be a JSON object");
  if (j.contains("format") && j.at("format") != "segcat-scene") {
    r.fail("format", "must be \"segcat-scene\"");
  }
  if (j.contains("version") && r.number(j.at("version"), "version") != 1) {
    r.fail("version", "unsupported version (this segcat reads 1)");
  }
  Scene scene;
  scene.name = r.string(j, "scene", "name", std::filesystem::path(source).stem().string());
  const double seed = r.number(j, "scene", "seed", 0);
  if (seed < 0 || seed > 4294967295.0) r.fail("seed", "must be in 0..4294967295");
  scene.seed = static_cast<std::uint32_t>(seed);
  scene.ambient = r.number(j, "scene", "ambient", scene.ambient);
  if (j.contains("lights")) {
    const auto& lights = j.at("lights");
    if (!lights.is_array()) r.fail("lights", "must be an array");
    for (std::size_t i = 0; i < lights.size(); ++i) {
      const std::string w = "lights[" + std::to_string(i) + "]";
      PointLight l;
      l.position = r.vector<3>(r.field(lights[i], w, "position"), w + ".position");
      l.intensity = r.number(lights[i], w, "intensity", l.intensity);
      l.falloff = r.number(lights[i], w, "falloff", l.falloff);
      if (!(l.falloff > 0)) r.fail(w + ".falloff", "must be positive");
      scene.lights.push_back(l);
    }
  }
  if (j.contains("camera")) {
    const auto& c = j.at("camera");
    if (!c.is_object()) r.fail("camera", "must be a JSON object");
    scene.rig.default_path = r.string(c, "camera", "default_path", scene.rig.default_path);
    try {
      pathKindFromName(scene.rig.default_path);
    } catch (const Error&) {
      r.fail("camera.default_path", "unknown path '" + scene.rig.default_path +
                                        "' (known: robot, handheld, orbit, static)");
    }
    if (c.contains("route")) {
      const auto& route = c.at("route");
      if (!route.is_array()) r.fail("camera.route", "must be an array of [x, y]");
      for (std::size_t i = 0; i < route.size(); ++i) {
        scene.rig.route.push_back(r.vector<2>(route[i], "camera.route[" + std::to_string(i) + "]"));
      }
    }
    if (c.contains("target")) scene.rig.target = r.vector<3>(c.at("target"), "camera.target");
    scene.rig.orbit_radius = r.number(c, "camera", "orbit_radius", scene.rig.orbit_radius);
    scene.rig.orbit_height = r.number(c, "camera", "orbit_height", scene.rig.orbit_height);
    if (c.contains("static_eye")) {
      scene.rig.static_eye = r.vector<3>(c.at("static_eye"), "camera.static_eye");
    }
  }
  const auto& objects = r.field(j, "scene", "objects");
  if (!objects.is_array()) r.fail("objects", "must be an array");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const auto& jo = objects[i];
    const std::string w = "objects[" + std::to_string(i) + "]";
    if (!jo.is_object()) r.fail(w, "must be a JSON object");
    SceneObject o;
    o.category = r.name(jo, w, "category", kCategoryNames, kBackground);
    o.instance_id = r.id(jo, w, "instance");
    o.name = r.string(jo, w, "name", categoryName(o.category));
    o.world_from_object = r.pose(jo, w);
    const auto& parts = r.field(jo, w, "parts");
    if (!parts.is_array() || parts.empty()) r.fail(w + ".parts", "must be a non-empty array");
    for (std::size_t k = 0; k < parts.size(); ++k) {
      const auto& jp = parts[k];
      const std::string pw = w + ".parts[" + std::to_string(k) + "]";
      if (!jp.is_object()) r.fail(pw, "must be a JSON object");
      Part p;
      p.part_id = r.id(jp, pw, "part");
      p.name = r.string(jp, pw, "name", "");
      p.primitive = static_cast<Primitive>(r.name(jp, pw, "primitive", kPrimitiveNames, 0));
      p.object_from_part = r.pose(jp, pw);
      p.size = r.vector<3>(r.field(jp, pw, "size"), pw + ".size");
      if (jp.contains("rgb")) {
        const Eigen::Vector3d c = r.vector<3>(jp.at("rgb"), pw + ".rgb");
        for (int ch = 0; ch < 3; ++ch) {
          if (c[ch] < 0 || c[ch] > 255) r.fail(pw + ".rgb", "channels must be in 0..255");
          p.rgb[static_cast<std::size_t>(ch)] = static_cast<std::uint8_t>(std::lround(c[ch]));
        }
      }
      p.texture = static_cast<Texture>(r.name(jp, pw, "texture", kTextureNames, 0));
      p.dark = r.boolean(jp, pw, "dark", false);
      p.shiny = r.boolean(jp, pw, "shiny", false);
      o.parts.push_back(p);
    }
    scene.add(std::move(o));
  }
  scene.finalize(source);
  return scene;
}

Scene loadSceneJson(const std::filesystem::path& path) {
  const std::string text = readInputFile(path.string(), kMaxConfigBytes, "scene file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string(), std::string("not valid JSON: ") + e.what());
  }
  return sceneFromJson(j, path.string());
}

void saveSceneJson(const Scene& scene, const std::filesystem::path& path) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << sceneToJson(scene).dump(1) << '\n';
    if (!out) throw Error(path.string(), "cannot write scene file");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error(path.string(), "cannot write scene file: " + ec.message());
}

}  // namespace segcat::synth
