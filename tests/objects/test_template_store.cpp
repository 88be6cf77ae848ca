#include "segcat/core.hpp"
#include "segcat/objects.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <sstream>

#include "sfv_fixtures.hpp"
namespace segcat {
namespace {

void spit(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

SegmentFeatureVector panel(float length, float width, float z) {
  return test::panelSfv(length, width, {0.1f, 0.2f, z}, 20, 60, 180);
}

TemplateStore sampleStore() {
  TemplateStore store;
  ObjectTemplate door(1);
  for (float d : {0.0f, 0.02f, 0.05f}) {
    const SegmentFeatureVector s[] = {panel(2.0f + d, 0.9f, 3.0f)};
    door.addSample(s);
  }
  door.source = "corridor frames 10-12";
  store.category("door").templates.push_back(door);
  ObjectTemplate cabinet(3);
  for (float d : {0.0f, 0.01f}) {
    SegmentFeatureVector a = panel(0.5f, 0.3f, 2.0f), b = panel(0.5f + d, 0.3f, 2.0f),
                         c = panel(0.5f, 0.3f + d, 2.0f);
    b.centroid.y() += 0.32f;
    c.centroid.y() += 0.64f + d;
    a.height = 0.9f;  // the cabinet was learned with gravity known, the door without
    b.height = 0.6f - d;
    c.height = 0.3f;
    a.tilt = 0.5f;  // the top
    b.tilt = 89.0f + d;
    c.tilt = 90.0f;
    const SegmentFeatureVector s[] = {a, b, c};
    cabinet.addSample(s);
  }
  store.category("file_cabinet").templates.push_back(cabinet);
  store.category("file_cabinet").templates.push_back(door);
  return store;
}

void expectSameStore(const TemplateStore& a, const TemplateStore& b) {
  ASSERT_EQ(a.categories.size(), b.categories.size());
  for (std::size_t c = 0; c < a.categories.size(); ++c) {
    EXPECT_EQ(a.categories[c].name, b.categories[c].name);
    ASSERT_EQ(a.categories[c].templates.size(), b.categories[c].templates.size());
    for (std::size_t t = 0; t < a.categories[c].templates.size(); ++t) {
      const ObjectTemplate& x = a.categories[c].templates[t];
      const ObjectTemplate& y = b.categories[c].templates[t];
      EXPECT_EQ(x.source, y.source);
      EXPECT_EQ(x.samples(), y.samples());
      ASSERT_EQ(x.segmentCount(), y.segmentCount());
      for (int s = 0; s < x.segmentCount(); ++s) {
        for (int f = 0; f < kSegmentFeatureCount; ++f) {
          ASSERT_EQ(x.segments[s].has(f), y.segments[s].has(f)) << segmentFeatureName(f);
          if (!x.segments[s].has(f)) continue;
          EXPECT_NEAR(x.segments[s].mean(f), y.segments[s].mean(f), 1e-9) << segmentFeatureName(f);
          EXPECT_NEAR(x.segments[s].stddev(f), y.segments[s].stddev(f), 1e-6)
              << segmentFeatureName(f);
        }
      }
      for (std::size_t e = 0; e < x.edges.size(); ++e) {
        for (int f = 0; f < kEdgeFeatureCount; ++f) {
          EXPECT_NEAR(x.edges[e].mean(f), y.edges[e].mean(f), 1e-9);
          EXPECT_NEAR(x.edges[e].stddev(f), y.edges[e].stddev(f), 1e-9);
        }
      }
    }
  }
}

TEST(TemplateStore, RoundTripThroughAFile) {
  test::TempDir dir;
  const auto path = (dir / "templates.json").string();
  const TemplateStore store = sampleStore();
  saveTemplateStore(store, path);
  const TemplateStore loaded = loadTemplateStore(path);
  expectSameStore(store, loaded);
  EXPECT_EQ(loaded.templateCount(), 3u);
  // Human-readable, with the format header.
  const std::string text = test::readFile(path);
  EXPECT_NE(text.find("\"format\": \"segcat-templates\""), std::string::npos);
  EXPECT_NE(text.find("\"version\": 1"), std::string::npos);
  EXPECT_NE(text.find("\"length\""), std::string::npos);
  EXPECT_NE(text.find('\n'), std::string::npos);
  // The height is written where it was measured: the cabinet's three STs, not the door's.
  int heights = 0;
  for (std::size_t at = text.find("\"height\""); at != std::string::npos;
       at = text.find("\"height\"", at + 1)) {
    ++heights;
  }
  EXPECT_EQ(heights, 3);
  EXPECT_TRUE(loaded.categories.at(1).templates.at(0).segments.at(1).has(kHeight));
  EXPECT_NEAR(loaded.categories.at(1).templates.at(0).segments.at(1).mean(kHeight), 0.595,
              1e-6);  // float heights
  EXPECT_FALSE(loaded.categories.at(0).templates.at(0).segments.at(0).has(kHeight));
  // And so is the tilt.
  int tilts = 0;
  for (std::size_t at = text.find("\"tilt\""); at != std::string::npos;
       at = text.find("\"tilt\"", at + 1)) {
    ++tilts;
  }
  EXPECT_EQ(tilts, 3);
  EXPECT_NEAR(loaded.categories.at(1).templates.at(0).segments.at(0).mean(kTilt), 0.5, 1e-6);
  EXPECT_FALSE(loaded.categories.at(0).templates.at(0).segments.at(0).has(kTilt));
  // No temporary file is left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1);
}

TEST(TemplateStore, AddToAnExistingStoreAndRemove) {
  test::TempDir dir;
  const auto path = (dir / "t.json").string();
  saveTemplateStore(sampleStore(), path);
  TemplateStore store = loadTemplateStoreOrEmpty(path);
  ObjectTemplate paper(1);
  const SegmentFeatureVector s[] = {panel(0.28f, 0.21f, 1.0f)};
  paper.addSample(s);
  store.category("paper").templates.push_back(paper);
  store.category("door").templates.push_back(paper);
  saveTemplateStore(store, path);
  TemplateStore again = loadTemplateStore(path);
  ASSERT_EQ(again.categories.size(), 3u);
  EXPECT_EQ(again.find("door")->templates.size(), 2u);
  EXPECT_EQ(again.find("paper")->templates.size(), 1u);
  EXPECT_TRUE(again.removeCategory("door"));
  EXPECT_FALSE(again.removeCategory("door"));
  EXPECT_EQ(again.find("door"), nullptr);
  EXPECT_EQ(again.categories.size(), 2u);
}

TEST(TemplateStore, MissingFile) {
  test::TempDir dir;
  const auto path = (dir / "none.json").string();
  try {
    loadTemplateStore(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(e.reason().find("no such template store"), std::string::npos);
  }
  EXPECT_TRUE(loadTemplateStoreOrEmpty(path).categories.empty());
}

struct BadFile {
  const char* text;
  const char* reason;  // part of the error's reason
};

class BrokenStore : public ::testing::TestWithParam<BadFile> {};

TEST_P(BrokenStore, IsAnErrorAndTheFileIsUntouched) {
  test::TempDir dir;
  const auto path = dir / "t.json";
  spit(path, GetParam().text);
  const std::string before = test::readFile(path);
  try {
    loadTemplateStore(path.string());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_NE(e.reason().find(GetParam().reason), std::string::npos) << e.reason();
  }
  // loadTemplateStoreOrEmpty (what `learn` uses) must not treat it as empty either.
  EXPECT_THROW(loadTemplateStoreOrEmpty(path.string()), Error);
  EXPECT_EQ(test::readFile(path), before);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BrokenStore,
    ::testing::Values(
        BadFile{"{\"format\": \"segcat-templates\", \"version\": 1, \"categ", "not valid JSON"},
        BadFile{"", "not valid JSON"}, BadFile{"[1,2]", "not a template store"},
        BadFile{"{\"format\": \"other\", \"version\": 1, \"categories\": []}",
                "not a template store"},
        BadFile{"{\"format\": \"segcat-templates\", \"version\": 2, \"categories\": []}",
                "version 2 is not supported"},
        BadFile{"{\"format\": \"segcat-templates\", \"categories\": []}", "version"},
        BadFile{"{\"format\": \"segcat-templates\", \"version\": 1}", "missing \"categories\""},
        BadFile{"{\"format\":\"segcat-templates\",\"version\":1,\"categories\":[{\"name\":\"a\","
                "\"templates\":[{\"samples\":1,\"segments\":[],\"edges\":[]}]}]}",
                "at least one segment"},
        BadFile{"{\"format\":\"segcat-templates\",\"version\":1,\"categories\":[{\"name\":\"a\","
                "\"templates\":[{\"samples\":1,\"segments\":[{\"length\":{\"mean\":1,\"std\":0}}],"
                "\"edges\":[]}]}]}",
                "categories[0].templates[0].segments[0]: missing \"width\""},
        BadFile{"{\"format\":\"segcat-templates\",\"version\":1,\"categories\":[{\"name\":\"a\","
                "\"templates\":[]},{\"name\":\"a\",\"templates\":[]}]}",
                "appears twice"}));

TEST(TemplateStore, NegativeStdAndEdgeCountAreRejected) {
  nlohmann::json j = templateStoreToJson(sampleStore());
  nlohmann::json bad = j;
  bad["categories"][0]["templates"][0]["segments"][0]["area"]["std"] = -1.0;
  EXPECT_THROW(templateStoreFromJson(bad, "x.json"), Error);
  bad = j;
  bad["categories"][1]["templates"][0]["edges"].erase(0);
  try {
    templateStoreFromJson(bad, "x.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(e.reason().find("needs 3 edges"), std::string::npos) << e.reason();
  }
  bad = j;
  bad["categories"][1]["templates"][0]["edges"][1]["b"] = 1;  // duplicate of (0,1)
  EXPECT_THROW(templateStoreFromJson(bad, "x.json"), Error);
  EXPECT_NO_THROW(templateStoreFromJson(j, "x.json"));
}

// Runs `body` in a child process (as user nobody when we are root, so that folder permissions
// apply) and returns its exit code.
template <class Body>
int inChild(bool drop_root, Body body) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (drop_root && geteuid() == 0) {
      if (setgid(65534) != 0 || setuid(65534) != 0) _exit(90);
    }
    _exit(body());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100 + WTERMSIG(status);
}

TEST(TemplateStore, UnwritableFolderIsAnErrorAndTheOldFileStays) {
  test::TempDir dir;
  const auto folder = dir / "ro";
  std::filesystem::create_directory(folder);
  const auto path = folder / "t.json";
  saveTemplateStore(sampleStore(), path.string());
  const std::string before = test::readFile(path);
  chmod(dir.path().c_str(), 0755);
  chmod(folder.c_str(), 0555);
  const int code = inChild(true, [&] {
    try {
      TemplateStore bigger = sampleStore();
      bigger.category("paper");
      saveTemplateStore(bigger, path.string());
      return 1;  // should have failed
    } catch (const Error& e) {
      return e.file() == path.string() &&
                     e.reason().find("cannot create a temporary file") != std::string::npos
                 ? 0
                 : 2;
    }
  });
  chmod(folder.c_str(), 0755);
  EXPECT_EQ(code, 0);
  EXPECT_EQ(test::readFile(path), before);
}

TEST(TemplateStore, FailedWriteLeavesTheOldFileAndNoTemporary) {
  test::TempDir dir;
  const auto path = dir / "t.json";
  saveTemplateStore(sampleStore(), path.string());
  const std::string before = test::readFile(path);
  // A file-size limit makes write() fail half-way, like a full disk.
  const int code = inChild(false, [&] {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit{64, 64};
    setrlimit(RLIMIT_FSIZE, &limit);
    try {
      saveTemplateStore(sampleStore(), path.string());
      return 1;
    } catch (const Error& e) {
      return e.reason().find("cannot write") != std::string::npos ? 0 : 2;
    }
  });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(test::readFile(path), before);
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1);
}

TEST(TemplateStore, SavingOntoAFolderIsAnError) {
  test::TempDir dir;
  EXPECT_THROW(saveTemplateStore(sampleStore(), dir.path().string()), Error);
}

// ---- issue 13: a store that would not load is never written; concurrent writers lose nothing ----

TEST(TemplateStore, ACategoryWithoutANameIsNeverWritten) {
  test::TempDir dir;
  const auto path = (dir / "t.json").string();
  saveTemplateStore(sampleStore(), path);
  const std::string before = test::readFile(path);
  TemplateStore bad = sampleStore();
  bad.category("").templates.push_back(bad.categories[0].templates[0]);
  try {
    saveTemplateStore(bad, path);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.reason(), "a category without a name cannot be stored (the old file is untouched)");
  }
  EXPECT_EQ(test::readFile(path), before);
  EXPECT_EQ(loadTemplateStore(path).categories.size(), 2u);
}

TEST(TemplateStore, ConcurrentUpdatesKeepEveryTemplate) {
  test::TempDir dir;
  const auto path = (dir / "t.json").string();
  const ObjectTemplate door = sampleStore().categories[0].templates[0];
  constexpr int kWriters = 4, kEach = 10;
  std::vector<pid_t> children;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t pid = fork();
    if (pid == 0) {
      try {
        for (int i = 0; i < kEach; ++i) {
          updateTemplateStore(path, [&](TemplateStore& s) {
            ObjectTemplate t = door;
            t.source = "writer " + std::to_string(w) + " run " + std::to_string(i);
            s.category("door").templates.push_back(t);
          });
        }
      } catch (...) {
        _exit(1);
      }
      _exit(0);
    }
    children.push_back(pid);
  }
  for (const pid_t pid : children) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  const TemplateStore store = loadTemplateStore(path);
  ASSERT_EQ(store.categories.size(), 1u);
  EXPECT_EQ(store.categories[0].templates.size(), static_cast<std::size_t>(kWriters * kEach));
}

TEST(TemplateStore, AHeldLockMakesAWriterWaitThenGiveUp) {
  test::TempDir dir;
  const auto path = (dir / "t.json").string();
  saveTemplateStore(sampleStore(), path);
  const TemplateStoreLock held(path);
  // flock locks belong to the open file: a second open in this process conflicts like another
  // process would.
  try {
    const TemplateStoreLock second(path, 0.1);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.reason(), "locked by another process (" + (dir / ".t.json.lock").string() +
                              ") for more than 0 s");
  }
  EXPECT_EQ(loadTemplateStore(path).templateCount(), 3u);  // readers need no lock
}

}  // namespace
}  // namespace segcat
