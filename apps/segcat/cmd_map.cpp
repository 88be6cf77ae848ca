// `segcat map DETECT_OUT [-o DIR]`: fuse a detect run's world-frame detections into objects and
// draw the top-down map (thesis Figure 6-20): map.json and map.png.
#include "commands.hpp"
#include "segcat/config.hpp"
#include "segcat/core.hpp"
#include "segcat/object_map.hpp"
#include "segcat/output.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>

namespace segcat::cli {
namespace {

namespace fs = std::filesystem;

struct MapOptions {
  std::string detect_dir;
  std::string output;  // "" = into detect_dir
  bool overwrite = false;
};

// Writes `target` through a temporary file beside it and a rename: an older file survives any
// failure.
void replaceFile(const fs::path& target, const std::function<bool(const fs::path&)>& write) {
  const fs::path tmp =
      target.parent_path() / ("." + target.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                              target.extension().string());
  if (!write(tmp)) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(target.string(), "cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(target.string(), "cannot replace: " + ec.message());
  }
}

void runMap(const MapOptions& o, const GlobalOptions& global) {
  const Config config = loadConfig(global.config_file);
  if (!fs::is_directory(o.detect_dir)) {
    throw Error(o.detect_dir, "not a folder (give a `segcat detect` output folder)");
  }
  const ObjectMap map =
      objectMapFromFrames(fs::path(o.detect_dir) / "frames.jsonl", config.object_map);
  const std::string json = toJsonText(map.toJson(), 2) + "\n";
  const cv::Mat picture = map.drawTopDown();
  if (o.output.empty()) {
    const fs::path dir(o.detect_dir);
    replaceFile(dir / "map.json", [&](const fs::path& p) {
      std::ofstream out(p, std::ios::trunc);
      out << json;
      out.close();
      return static_cast<bool>(out);
    });
    replaceFile(dir / "map.png", [&](const fs::path& p) {
      try {
        writeImage(p, picture);
        return true;
      } catch (const Error&) {
        return false;
      }
    });
  } else {
    OutputFolder folder(o.output, o.overwrite, {o.detect_dir, global.config_file});
    folder.writeText("map.json", json);
    folder.writeImage("map.png", picture);
    folder.commit();
  }
  if (global.quiet) return;
  std::map<std::string, int> per_category;
  for (const MapObject& m : map.objects()) {
    if (m.sightings >= config.object_map.min_sightings) ++per_category[m.category];
  }
  const int objects = map.mappedObjectCount();
  std::printf("%d object%s from %zu detections over %zu posed frames", objects,
              objects == 1 ? "" : "s", map.sightings().size(), map.trajectory().size());
  const char* sep = ": ";
  for (const auto& [name, n] : per_category) {
    std::printf("%s%s %d", sep, name.c_str(), n);
    sep = ", ";
  }
  std::printf("\n");
}

}  // namespace

void addMapCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand(
      "map", "fuse a detect run's detections into object positions: map.json and map.png");
  auto o = std::make_shared<MapOptions>();
  cmd->add_option("DETECT_OUT", o->detect_dir, "output folder of `segcat detect` (frames.jsonl)")
      ->required();
  cmd->add_option("-o,--output", o->output,
                  "write map.json and map.png into this new folder (default: into DETECT_OUT)");
  cmd->add_flag("--overwrite", o->overwrite, "replace an existing -o folder");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  cmd->add_flag("--quiet", global.quiet, "print nothing");
  cmd->callback([o, &global] { runMap(*o, global); });
}

}  // namespace segcat::cli
