// Colour/depth image pairs named by --color/--depth patterns: printf (%04d), glob (*), or one file.
#include "io/detail.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <regex>

namespace segcat::io {
namespace {

constexpr double kAssumedFrameRate = 30.0;  // Hz, frame number -> time when nothing says better

// A file-name pattern: `prefix<frame number or *>suffix` in one folder, or a single file.
struct FilePattern {
  enum class Kind { kSingle, kNumber, kGlob };
  Kind kind = Kind::kSingle;
  fs::path folder;
  std::string prefix, suffix;  // file name around the variable part
  std::string conversion;      // printf conversion of the frame number, e.g. "%04d"
  std::string flag;            // --color / --depth, for errors
};

FilePattern parsePattern(const std::string& flag, const std::string& text, const fs::path& base) {
  if (text.empty()) throw Error(flag, "missing: image pairs need both --color and --depth");
  FilePattern p;
  p.flag = flag;
  const fs::path full = fs::path(text).is_absolute() ? fs::path(text) : base / text;
  p.folder = full.parent_path();
  const std::string folder = p.folder.string();
  if (folder.find('*') != std::string::npos ||
      std::regex_search(folder, std::regex("%0?\\d*[diu]"))) {
    throw Error(flag, "'" + text + "': the frame number (%d) or * must be in the file name");
  }
  const std::string name = full.filename().string();
  static const std::regex conversion("%(0?\\d*)[diu]");
  std::string literal;  // name with %% resolved, and a marker where the variable part is
  int variables = 0;
  for (std::size_t i = 0; i < name.size(); ++i) {
    if (name[i] == '%') {
      if (i + 1 < name.size() && name[i + 1] == '%') {
        literal.push_back('%');
        ++i;
        continue;
      }
      std::smatch m;
      const std::string rest = name.substr(i);
      if (!std::regex_search(rest, m, conversion, std::regex_constants::match_continuous)) {
        throw Error(flag, "'" + text + "': only an integer conversion like %d or %04d is allowed");
      }
      if (variables++ > 0) throw Error(flag, "'" + text + "': more than one frame number");
      p.kind = FilePattern::Kind::kNumber;
      p.conversion = m[0];
      p.prefix = literal;
      literal.clear();
      i += static_cast<std::size_t>(m.length(0)) - 1;
    } else if (name[i] == '*') {
      if (variables++ > 0) throw Error(flag, "'" + text + "': more than one frame number or *");
      p.kind = FilePattern::Kind::kGlob;
      p.prefix = literal;
      literal.clear();
    } else {
      literal.push_back(name[i]);
    }
  }
  if (p.kind == FilePattern::Kind::kSingle) {
    p.prefix = literal;
  } else {
    p.suffix = literal;
  }
  return p;
}

// Files matching a numbered or glob pattern, by their variable part.
std::map<std::string, fs::path> listMatches(const FilePattern& p) {
  std::error_code ec;
  if (!fs::is_directory(p.folder, ec))
    throw Error(p.folder.string(), "no such folder (" + p.flag + ")");
  std::map<std::string, fs::path> matches;
  for (const auto& item : fs::directory_iterator(p.folder, ec)) {
    const std::string name = item.path().filename().string();
    if (name.size() <= p.prefix.size() + p.suffix.size() || name.rfind(p.prefix, 0) != 0 ||
        name.compare(name.size() - p.suffix.size(), p.suffix.size(), p.suffix) != 0) {
      continue;
    }
    const std::string middle =
        name.substr(p.prefix.size(), name.size() - p.prefix.size() - p.suffix.size());
    if (p.kind == FilePattern::Kind::kNumber) {
      if (middle.find_first_not_of("0123456789") != std::string::npos || middle.size() > 9)
        continue;
      // Exactly what the printf pattern would produce for that number (so %04d skips "12").
      char formatted[32];
      std::snprintf(formatted, sizeof formatted, p.conversion.c_str(), std::stoi(middle));
      if (middle != formatted) continue;
    }
    // Numbered files are keyed by their number, so %04d colour pairs with %d depth.
    matches.emplace(
        p.kind == FilePattern::Kind::kNumber ? std::to_string(std::stoi(middle)) : middle,
        item.path());
  }
  return matches;
}

}  // namespace

std::unique_ptr<FrameSource> openPattern(const fs::path& folder, const SourceOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw Error(folder.string(),
                fs::exists(folder, ec)
                    ? "not a folder (--color/--depth patterns are relative to a folder)"
                    : "no such folder");
  }
  const FilePattern color = parsePattern("--color", options.color_pattern, folder);
  const FilePattern depth = parsePattern("--depth", options.depth_pattern, folder);
  if (color.kind != depth.kind) {
    throw Error("--color/--depth", "both need a frame number (%d), both a *, or neither");
  }
  Warnings warnings;
  const std::string source_name = folder.string();
  std::vector<PairEntry> entries;
  if (color.kind == FilePattern::Kind::kSingle) {
    PairEntry e;
    e.color = color.folder / color.prefix;
    e.depth = depth.folder / depth.prefix;
    for (const fs::path& f : {e.color, e.depth}) {
      requireRegularFile(f.string(), "image file");
    }
    entries.push_back(std::move(e));
  } else {
    const auto colors = listMatches(color);
    const auto depths = listMatches(depth);
    std::vector<std::string> keys;
    std::size_t unpaired = 0;
    std::string first_unpaired;
    for (const auto& [key, path] : colors) {
      if (depths.count(key) != 0) {
        keys.push_back(key);
      } else if (unpaired++ == 0) {
        first_unpaired = path.string();
      }
    }
    for (const auto& [key, path] : depths) {
      if (colors.count(key) == 0 && unpaired++ == 0) first_unpaired = path.string();
    }
    if (keys.empty()) {
      throw Error(source_name, "no colour/depth pair matches --color '" + options.color_pattern +
                                   "' and --depth '" + options.depth_pattern + "'");
    }
    if (unpaired > 0) {
      warnings.add(source_name + ": " + std::to_string(unpaired) +
                   " image(s) without a partner skipped (first: " + first_unpaired + ")");
    }
    const bool numbered = color.kind == FilePattern::Kind::kNumber;
    std::sort(keys.begin(), keys.end(), [numbered](const std::string& a, const std::string& b) {
      return numbered ? std::stol(a) < std::stol(b) : naturalLess(a, b);
    });
    for (const std::string& key : keys) {
      PairEntry e;
      e.color = colors.at(key);
      e.depth = depths.at(key);
      if (numbered) {
        e.timestamp = static_cast<double>(std::stol(key)) / kAssumedFrameRate;
      } else {
        e.timestamp = timestampFromName(key).value_or(static_cast<double>(entries.size()) /
                                                      kAssumedFrameRate);
      }
      entries.push_back(std::move(e));
    }
  }
  if (!options.poses_file.empty()) {
    const fs::path file = fs::path(options.poses_file).is_absolute() ? fs::path(options.poses_file)
                                                                     : folder / options.poses_file;
    const std::vector<StampedPose> poses = readTumTrajectory(file);
    if (poses.size() != entries.size()) {
      warnings.add(file.string() + ": " + std::to_string(poses.size()) + " poses for " +
                   std::to_string(entries.size()) +
                   " frames (line i = frame i; the rest have none)");
    }
    for (std::size_t i = 0; i < entries.size() && i < poses.size(); ++i) {
      entries[i].timestamp = poses[i].timestamp;
      entries[i].world_from_camera = poses[i].world_from_camera;
    }
  }
  IntrinsicsSpec k = chooseIntrinsicsOrDefault(options, folder, std::nullopt, warnings);
  return makePairSource(source_name, "pattern", std::move(entries), depthDecoding(options, 1000.0),
                        std::move(k), std::move(warnings));
}

}  // namespace segcat::io

namespace segcat {

FrameNumberPattern::FrameNumberPattern(const std::string& pattern, const std::string& flag) {
  auto fail = [&](const std::string& reason) {
    throw Error(flag, "'" + pattern + "': " + reason +
                          " (give one frame number as %d or %0Nd, e.g. 'gt/%06d.png')");
  };
  std::string* part = &prefix_;
  int numbers = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      part->push_back(pattern[i]);
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      part->push_back('%');
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    int width = 0;
    if (j < pattern.size() && pattern[j] == '0') {
      ++j;
      if (j >= pattern.size() || pattern[j] < '1' || pattern[j] > '9') {
        fail("only %d or %0Nd with N from 1 to 9 is allowed");
      }
      width = pattern[j++] - '0';
    }
    if (j >= pattern.size() || pattern[j] != 'd') fail("only %d or %0Nd is allowed");
    if (++numbers > 1) fail("more than one frame number");
    width_ = width;
    part = &suffix_;
    i = j;
  }
  if (numbers == 0) fail("no frame number");
  valid_ = true;
}

std::string FrameNumberPattern::escaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    out.push_back(c);
    if (c == '%') out.push_back('%');
  }
  return out;
}

std::string FrameNumberPattern::format(int frame) const {
  std::string digits = std::to_string(frame < 0 ? -static_cast<long long>(frame) : frame);
  if (static_cast<int>(digits.size()) < width_ - (frame < 0 ? 1 : 0)) {
    digits.insert(0, static_cast<std::size_t>(width_ - (frame < 0 ? 1 : 0)) - digits.size(), '0');
  }
  if (frame < 0) digits.insert(0, 1, '-');
  return prefix_ + digits + suffix_;
}

}  // namespace segcat
