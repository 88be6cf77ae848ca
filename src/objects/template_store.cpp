// The template store file (SPEC §6): versioned, human-readable JSON, written atomically.
#include "segcat/core.hpp"
#include "segcat/json_text.hpp"
#include "segcat/objects.hpp"

#include "core/json_number.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

namespace segcat {
namespace {

constexpr const char* kFormat = "segcat-templates";
constexpr int kVersion = 1;

nlohmann::json summaryJson(double mean, double stddev) {
  return nlohmann::json{{"mean", mean}, {"std", stddev}};
}

// Reading with the position in the file in every error message.
class Reader {
 public:
  explicit Reader(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& where, const std::string& reason) const {
    throw Error(source_, where.empty() ? reason : where + ": " + reason);
  }

  const nlohmann::json& member(const nlohmann::json& object, const char* key,
                               const std::string& where) const {
    if (!object.is_object()) fail(where, "should be a JSON object");
    const auto it = object.find(key);
    if (it == object.end()) fail(where, std::string("missing \"") + key + "\"");
    return *it;
  }

  double number(const nlohmann::json& object, const char* key, const std::string& where) const {
    const auto& v = member(object, key, where);
    if (!v.is_number()) fail(where + "." + key, "should be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(where + "." + key, "is not finite");
    return x;
  }

  std::int64_t count(const nlohmann::json& object, const char* key,
                     const std::string& where) const {
    const auto n = detail::wholeNumberIn(member(object, key, where), 0,
                                         std::numeric_limits<std::int64_t>::max());
    if (!n) fail(where + "." + key, "should be a non-negative integer");
    return *n;
  }

  const nlohmann::json& array(const nlohmann::json& object, const char* key,
                              const std::string& where) const {
    const auto& v = member(object, key, where);
    if (!v.is_array()) fail(where + "." + key, "should be an array");
    return v;
  }

  FeatureSummary summary(const nlohmann::json& object, const char* key,
                         const std::string& where) const {
    const std::string here = where + "." + key;
    const auto& v = member(object, key, where);
    FeatureSummary s{number(v, "mean", here), number(v, "std", here)};
    if (s.std < 0) fail(here + ".std", "is negative");
    return s;
  }

 private:
  const std::string& source_;
};

ObjectTemplate readTemplate(const Reader& r, const nlohmann::json& j, const std::string& where) {
  const std::int64_t samples = r.count(j, "samples", where);
  const auto& segs = r.array(j, "segments", where);
  const auto& edges = r.array(j, "edges", where);
  const int n = static_cast<int>(segs.size());
  if (n < 1) r.fail(where + ".segments", "a template needs at least one segment");
  if (static_cast<int>(edges.size()) != n * (n - 1) / 2) {
    r.fail(where + ".edges", "a template of " + std::to_string(n) + " segments needs " +
                                 std::to_string(n * (n - 1) / 2) + " edges, found " +
                                 std::to_string(edges.size()));
  }
  ObjectTemplate t(n);
  if (j.contains("source")) {
    if (!j.at("source").is_string()) r.fail(where + ".source", "should be a string");
    t.source = j.at("source").get<std::string>();
  }
  for (int i = 0; i < n; ++i) {
    const std::string here = where + ".segments[" + std::to_string(i) + "]";
    std::array<FeatureSummary, kSegmentFeatureCount> f;
    for (int k = 0; k < kSegmentFeatureCount; ++k) {
      // The height is optional: templates learned without gravity (and older files) lack it.
      if (gravityFeature(k) && segs[i].is_object() && !segs[i].contains(segmentFeatureName(k))) {
        f[k] = {std::numeric_limits<double>::quiet_NaN(), 0.0};
        continue;
      }
      f[k] = r.summary(segs[i], segmentFeatureName(k), here);
    }
    t.segments[i] = SegmentTemplate::fromSummary(samples, f);
  }
  std::vector<bool> seen(edges.size(), false);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const std::string here = where + ".edges[" + std::to_string(e) + "]";
    const std::int64_t a = r.count(edges[e], "a", here);
    const std::int64_t b = r.count(edges[e], "b", here);
    if (a >= n || b >= n || a == b) {
      r.fail(here, "edge (" + std::to_string(a) + ", " + std::to_string(b) +
                       ") does not join two different segments of the template");
    }
    const int index = ObjectTemplate::edgeIndex(static_cast<int>(a), static_cast<int>(b), n);
    if (seen[index]) r.fail(here, "duplicate edge");
    seen[index] = true;
    std::array<FeatureSummary, kEdgeFeatureCount> f;
    for (int k = 0; k < kEdgeFeatureCount; ++k)
      f[k] = r.summary(edges[e], edgeFeatureName(k), here);
    t.edges[index] = EdgeTemplate::fromSummary(samples, f);
  }
  return t;
}

// Writes `contents` to `path` so that readers see either the old file or the whole new one.
void writeFileAtomically(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.filename().empty()) throw Error(path, "not a file name");
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw Error(path, "is a folder, not a template store");
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string temp_name = target.filename().string();
  temp_name.insert(temp_name.begin(), '.');  // hidden, beside the target: same file system
  temp_name += ".tmp-XXXXXX";
  std::string temp = (dir / temp_name).string();
  const int fd = ::mkstemp(temp.data());
  if (fd < 0) {
    throw Error(path, "cannot create a temporary file in " + dir.string() + ": " +
                          std::strerror(errno) + " (the old file is untouched)");
  }
  auto failWith = [&](const std::string& what) {
    const std::string reason = what + ": " + std::strerror(errno) + " (the old file is untouched)";
    ::close(fd);
    ::unlink(temp.c_str());
    throw Error(path, reason);
  };
  // Keep the old file's permissions; a new store is world-readable like any text file.
  struct stat old_stat {};
  const mode_t mode = ::stat(path.c_str(), &old_stat) == 0 ? (old_stat.st_mode & 07777) : 0644;
  if (::fchmod(fd, mode) != 0) failWith("cannot set permissions of " + temp);
  const char* data = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      failWith("cannot write " + temp);
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) failWith("cannot flush " + temp);
  if (::close(fd) != 0) {
    const std::string reason = std::string("cannot close ") + temp + ": " + std::strerror(errno);
    ::unlink(temp.c_str());
    throw Error(path, reason + " (the old file is untouched)");
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::string("cannot replace the file: ") + std::strerror(errno);
    ::unlink(temp.c_str());
    throw Error(path, reason + " (the old file is untouched)");
  }
  // Make the rename itself durable.
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace

nlohmann::json templateStoreToJson(const TemplateStore& store) {
  nlohmann::json categories = nlohmann::json::array();
  for (const auto& c : store.categories) {
    nlohmann::json templates = nlohmann::json::array();
    for (const auto& t : c.templates) {
      nlohmann::json segs = nlohmann::json::array();
      for (const auto& st : t.segments) {
        nlohmann::json s = nlohmann::json::object();
        for (int k = 0; k < kSegmentFeatureCount; ++k) {
          if (!gravityFeature(k) || st.has(k))
            s[segmentFeatureName(k)] = summaryJson(st.mean(k), st.stddev(k));
        }
        segs.push_back(std::move(s));
      }
      nlohmann::json edges = nlohmann::json::array();
      const int n = t.segmentCount();
      for (int a = 0; a < n; ++a) {
        for (int b = a + 1; b < n; ++b) {
          const EdgeTemplate& et = t.edge(a, b);
          nlohmann::json e{{"a", a}, {"b", b}};
          for (int k = 0; k < kEdgeFeatureCount; ++k) {
            e[edgeFeatureName(k)] = summaryJson(et.mean(k), et.stddev(k));
          }
          edges.push_back(std::move(e));
        }
      }
      templates.push_back({{"source", t.source},
                           {"samples", t.samples()},
                           {"segments", std::move(segs)},
                           {"edges", std::move(edges)}});
    }
    categories.push_back({{"name", c.name}, {"templates", std::move(templates)}});
  }
  return {{"format", kFormat}, {"version", kVersion}, {"categories", std::move(categories)}};
}

TemplateStore templateStoreFromJson(const nlohmann::json& json, const std::string& source) {
  const Reader r(source);
  if (!json.is_object()) r.fail("", "not a template store (the top level is not a JSON object)");
  const auto format = json.find("format");
  if (format == json.end() || !format->is_string() || format->get<std::string>() != kFormat) {
    r.fail("", std::string("not a template store (\"format\" is not \"") + kFormat + "\")");
  }
  const auto version = json.find("version");
  if (version == json.end() || !version->is_number_integer()) {
    r.fail("", "template store without an integer \"version\"");
  }
  if (version->get<std::int64_t>() != kVersion) {
    r.fail("", "template store version " + version->dump() +
                   " is not supported (this segcat reads " + std::to_string(kVersion) + ")");
  }
  TemplateStore store;
  const auto& cats = r.array(json, "categories", "");
  for (std::size_t i = 0; i < cats.size(); ++i) {
    const std::string where = "categories[" + std::to_string(i) + "]";
    const auto& name = r.member(cats[i], "name", where);
    if (!name.is_string() || name.get<std::string>().empty()) {
      r.fail(where + ".name", "should be a non-empty string");
    }
    if (store.find(name.get<std::string>()) != nullptr) {
      r.fail(where + ".name", "category \"" + name.get<std::string>() + "\" appears twice");
    }
    Category c{name.get<std::string>(), {}};
    const auto& templates = r.array(cats[i], "templates", where);
    for (std::size_t k = 0; k < templates.size(); ++k) {
      c.templates.push_back(
          readTemplate(r, templates[k], where + ".templates[" + std::to_string(k) + "]"));
    }
    store.categories.push_back(std::move(c));
  }
  return store;
}

TemplateStore loadTemplateStore(const std::string& path) {
  const std::string text = readInputFile(path, kMaxStoreBytes, "template store");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path, std::string("not valid JSON (broken template store): ") + e.what());
  }
  return templateStoreFromJson(json, path);
}

TemplateStore loadTemplateStoreOrEmpty(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(std::filesystem::symlink_status(path, ec))) return {};
  return loadTemplateStore(path);
}

void saveTemplateStore(const TemplateStore& store, const std::string& path) {
  for (std::size_t i = 0; i < store.categories.size(); ++i) {
    const std::string& name = store.categories[i].name;
    if (name.empty()) {
      throw Error(path, "a category without a name cannot be stored (the old file is untouched)");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (store.categories[k].name == name) {
        throw Error(path, "category \"" + name + "\" appears twice (the old file is untouched)");
      }
    }
  }
  writeFileAtomically(path, toJsonText(templateStoreToJson(store), 2) + "\n");
}

namespace {

std::string lockFileName(const std::string& path) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
  std::string name(1, '.');
  name.append(target.filename().string()).append(".lock");
  return (dir / name).string();
}

}  // namespace

TemplateStoreLock::TemplateStoreLock(const std::string& path, double timeout_s) {
  if (std::filesystem::path(path).filename().empty()) throw Error(path, "not a file name");
  const std::string lock_path = lockFileName(path);
  fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd_ < 0) {
    throw Error(path, "cannot create the lock file " + lock_path + ": " + std::strerror(errno));
  }
  const auto start = std::chrono::steady_clock::now();
  while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    if (error != EWOULDBLOCK && error != EINTR) {
      ::close(fd_);
      throw Error(path, "cannot lock " + lock_path + ": " + std::strerror(error));
    }
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
        timeout_s) {
      ::close(fd_);
      throw Error(path, "locked by another process (" + lock_path + ") for more than " +
                            std::to_string(static_cast<int>(timeout_s)) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

TemplateStoreLock::~TemplateStoreLock() {
  ::close(fd_);  // releases the lock
}

TemplateStore updateTemplateStore(const std::string& path,
                                  const std::function<void(TemplateStore&)>& change) {
  const TemplateStoreLock lock(path);
  TemplateStore store = loadTemplateStoreOrEmpty(path);
  change(store);
  saveTemplateStore(store, path);
  return store;
}

}  // namespace segcat
