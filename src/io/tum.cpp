// TUM RGB-D folders: rgb.txt/depth.txt (or associations.txt), groundtruth.txt, depth /5000.
#include "io/detail.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <regex>
#include <tuple>

namespace segcat::io {
namespace {

constexpr double kTumDepthUnitsPerMetre = 5000.0;  // TUM convention

const char* const kAssociationNames[] = {"associations.txt", "association.txt", "associate.txt"};

struct Stamped {
  double timestamp;
  fs::path file;
};

// `timestamp path` lines (rgb.txt, depth.txt).
std::vector<Stamped> readFileList(const fs::path& list, const fs::path& folder) {
  std::vector<Stamped> items;
  for (const TableRow& row : readTable(list)) {
    if (row.fields.size() < 2) {
      throw Error(list.string(),
                  "line " + std::to_string(row.line) + ": expected 'timestamp filename'");
    }
    items.push_back({parseNumber(row.fields[0], list, row.line), folder / row.fields[1]});
  }
  if (items.empty()) throw Error(list.string(), "empty list file (no 'timestamp filename' lines)");
  return items;
}

// rgb.txt/depth.txt entries paired by associateByTime().
std::vector<PairEntry> associate(const std::vector<Stamped>& rgb,
                                 const std::vector<Stamped>& depth) {
  const auto times = [](const std::vector<Stamped>& items) {
    std::vector<double> t;
    t.reserve(items.size());
    for (const Stamped& s : items) t.push_back(s.timestamp);
    return t;
  };
  std::vector<PairEntry> entries;
  for (const auto& [i, j] : associateByTime(times(rgb), times(depth))) {
    PairEntry e;
    e.color = rgb[i].file;
    e.depth = depth[j].file;
    e.timestamp = rgb[i].timestamp;
    entries.push_back(std::move(e));
  }
  return entries;
}

bool mentions(const std::string& path, std::initializer_list<const char*> words) {
  const std::string l = lower(path);
  return std::any_of(words.begin(), words.end(),
                     [&l](const char* w) { return l.find(w) != std::string::npos; });
}

// `t1 path1 t2 path2` lines in either order: the depth column is the one whose paths say "depth"
// (or, failing that, whose other column says rgb/color/colour).
std::vector<PairEntry> readAssociations(const fs::path& file, const fs::path& folder,
                                        Warnings& warnings) {
  const std::vector<TableRow> rows = readTable(file);
  if (rows.empty()) throw Error(file.string(), "empty list file (no associations)");
  int first_is_depth = 0, second_is_depth = 0;
  for (const TableRow& row : rows) {
    if (row.fields.size() < 4) {
      throw Error(file.string(), "line " + std::to_string(row.line) +
                                     ": expected 'timestamp rgb_file timestamp depth_file'");
    }
    const std::string& a = row.fields[1];
    const std::string& b = row.fields[3];
    const bool a_depth = mentions(a, {"depth"}), b_depth = mentions(b, {"depth"});
    const bool a_rgb = mentions(a, {"rgb", "color", "colour"});
    const bool b_rgb = mentions(b, {"rgb", "color", "colour"});
    if ((a_depth && !b_depth) || (!a_depth && !b_depth && b_rgb && !a_rgb)) ++first_is_depth;
    if ((b_depth && !a_depth) || (!a_depth && !b_depth && a_rgb && !b_rgb)) ++second_is_depth;
  }
  const bool swapped = first_is_depth > second_is_depth;
  if (first_is_depth == 0 && second_is_depth == 0) {
    warnings.add(file.string() +
                 ": cannot tell colour from depth by the file names; assuming 'rgb depth' order");
  }
  std::vector<PairEntry> entries;
  for (const TableRow& row : rows) {
    const std::size_t c = swapped ? 2 : 0, d = swapped ? 0 : 2;
    PairEntry e;
    e.timestamp = parseNumber(row.fields[c], file, row.line);
    parseNumber(row.fields[d], file, row.line);  // validated, not used: the frame time is colour's
    e.color = folder / row.fields[c + 1];
    e.depth = folder / row.fields[d + 1];
    entries.push_back(std::move(e));
  }
  return entries;
}

// TUM's published ROS-default calibrations by the folder name (freiburg1/fr1, ...).
std::optional<IntrinsicsSpec> tumIntrinsicsFromName(const fs::path& folder) {
  static const std::regex pattern(R"((^|[^a-z0-9])(freiburg|fr)([123])([^0-9]|$))");
  std::error_code ec;
  const fs::path absolute = fs::weakly_canonical(fs::absolute(folder, ec), ec);
  for (const fs::path& name : {absolute.filename(), absolute.parent_path().filename()}) {
    std::smatch m;
    const std::string text = lower(name.string());
    if (!std::regex_search(text, m, pattern)) continue;
    IntrinsicsSpec k;
    k.width = 640;
    k.height = 480;
    switch (m[3].str()[0]) {
      case '1':
        k.fx = 517.3, k.fy = 516.5, k.cx = 318.6, k.cy = 255.3;
        break;
      case '2':
        k.fx = 520.9, k.fy = 521.0, k.cx = 325.1, k.cy = 249.7;
        break;
      default:
        k.fx = 535.4, k.fy = 539.2, k.cx = 320.1, k.cy = 247.6;
        break;
    }
    k.origin = std::string("TUM fr") + m[3].str() + " (folder name)";
    return k;
  }
  return std::nullopt;
}

std::optional<fs::path> associationFile(const fs::path& folder) {
  for (const char* name : kAssociationNames) {
    std::error_code ec;
    if (fs::is_regular_file(folder / name, ec)) return folder / name;
  }
  return std::nullopt;
}

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> associateByTime(const std::vector<double>& color,
                                                                 const std::vector<double>& depth) {
  // Both sorted by time (stable: equal times keep their order), as associate.py does.
  const auto order = [](const std::vector<double>& t) {
    std::vector<std::size_t> idx(t.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::stable_sort(idx.begin(), idx.end(),
                     [&t](std::size_t a, std::size_t b) { return t[a] < t[b]; });
    return idx;
  };
  const std::vector<std::size_t> rgb = order(color), dep = order(depth);
  std::vector<double> dt_sorted(dep.size());
  for (std::size_t j = 0; j < dep.size(); ++j) dt_sorted[j] = depth[dep[j]];
  std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;  // |dt|, rank i, rank j
  for (std::size_t i = 0; i < rgb.size(); ++i) {
    const double t = color[rgb[i]];
    auto j = static_cast<std::size_t>(
        std::lower_bound(dt_sorted.begin(), dt_sorted.end(), t - kMaxAssociationDifference) -
        dt_sorted.begin());
    for (; j < dt_sorted.size() && dt_sorted[j] < t + kMaxAssociationDifference; ++j) {
      const double dt = std::abs(dt_sorted[j] - t);
      if (dt < kMaxAssociationDifference) candidates.emplace_back(dt, i, j);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<char> rgb_used(rgb.size(), 0), depth_used(dep.size(), 0);
  std::vector<std::pair<std::size_t, std::size_t>> matches;
  for (const auto& [dt, i, j] : candidates) {
    if (rgb_used[i] || depth_used[j]) continue;
    rgb_used[i] = depth_used[j] = 1;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());  // by colour rank
  for (auto& [i, j] : matches) {
    i = rgb[i];
    j = dep[j];
  }
  return matches;
}

bool looksLikeTum(const fs::path& folder) {
  std::error_code ec;
  return associationFile(folder).has_value() || (fs::is_regular_file(folder / "rgb.txt", ec) &&
                                                 fs::is_regular_file(folder / "depth.txt", ec));
}

namespace {

// A tour written by `segcat synth` (its scene.json says "segcat-scene") has a level world frame:
// z up, the floor at z = 0 (docs/synth.md).
std::optional<WorldGravity> synthGravity(const fs::path& folder, Warnings& warnings) {
  constexpr std::size_t kMaxSceneBytes = 64u << 20;  // a rendered tour's scene is ~0.1 MB
  std::error_code ec;
  const fs::path scene = folder / "scene.json";
  if (!fs::is_regular_file(scene, ec)) return std::nullopt;
  std::string text;
  try {
    text = readInputFile(scene.string(), kMaxSceneBytes, "scene file");
  } catch (const Error& e) {
    warnings.add(scene.string() + ": " + e.reason() +
                 ", so the world frame is not known to be level");
    return std::nullopt;
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) {
    warnings.add(scene.string() + ": not JSON, so the world frame is not known to be level");
    return std::nullopt;
  }
  if (!j.is_object()) return std::nullopt;
  const auto format = j.find("format");
  if (format == j.end() || !format->is_string() || *format != "segcat-scene") return std::nullopt;
  return WorldGravity{};
}

}  // namespace

std::unique_ptr<FrameSource> openTum(const fs::path& folder, const SourceOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw Error(folder.string(),
                fs::exists(folder, ec) ? "not a folder (TUM input is a folder)" : "no such folder");
  }
  Warnings warnings;
  std::vector<PairEntry> entries;
  if (const auto assoc = associationFile(folder)) {
    entries = readAssociations(*assoc, folder, warnings);
  } else if (fs::is_regular_file(folder / "rgb.txt", ec) ||
             fs::is_regular_file(folder / "depth.txt", ec)) {
    std::vector<Stamped> rgb =
        readFileList(folder / "rgb.txt", folder);  // rgb first: errors in order
    std::vector<Stamped> depth = readFileList(folder / "depth.txt", folder);
    entries = associate(std::move(rgb), std::move(depth));
    if (entries.empty()) {
      throw Error(folder.string(), "no rgb.txt/depth.txt stamps within 0.02 s of each other");
    }
  } else {
    throw Error(folder.string(),
                "not a TUM RGB-D folder: no rgb.txt + depth.txt or associations.txt");
  }
  if (fs::is_regular_file(folder / "groundtruth.txt", ec)) {
    std::vector<StampedPose> trajectory = readTumTrajectory(folder / "groundtruth.txt");
    std::stable_sort(
        trajectory.begin(), trajectory.end(),
        [](const StampedPose& a, const StampedPose& b) { return a.timestamp < b.timestamp; });
    for (PairEntry& e : entries) e.world_from_camera = poseAt(trajectory, e.timestamp);
  }
  dropMissingFiles(entries, folder.string(), warnings);
  const DepthDecoding decoding = depthDecoding(options, kTumDepthUnitsPerMetre);
  IntrinsicsSpec k =
      chooseIntrinsicsOrDefault(options, folder, tumIntrinsicsFromName(folder), warnings);
  std::optional<WorldGravity> gravity = synthGravity(folder, warnings);
  return makePairSource(folder.string(), "tum", std::move(entries), decoding, std::move(k),
                        std::move(warnings), gravity);
}

}  // namespace segcat::io
