#include "segcat/objects.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace segcat {
namespace {

std::string makeStore(const test::TempDir& dir) {
  TemplateStore store;
  SegmentFeatureVector s;
  s.length = 2.0f;
  s.width = 0.9f;
  s.area = 1.8f;
  ObjectTemplate door(1);
  const SegmentFeatureVector one[] = {s};
  door.addSample(one);
  door.addSample(one);
  store.category("door").templates = {door, door};
  ObjectTemplate chair(2);
  SegmentFeatureVector t = s;
  t.centroid = {0, 0.4f, 0};
  const SegmentFeatureVector two[] = {s, t};
  chair.addSample(two);
  store.category("chair").templates = {chair};
  const auto path = (dir / "t.json").string();
  saveTemplateStore(store, path);
  return path;
}

TEST(TemplatesCli, ListShowRemove) {
  test::TempDir dir;
  const std::string path = makeStore(dir);
  auto r = test::runSegcat("templates list -t '" + path + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("door"), std::string::npos);
  EXPECT_NE(r.out.find("1/2, 1/2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2/1"), std::string::npos) << r.out;

  r = test::runSegcat("templates list --json -t '" + path + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[1]["category"], "chair");
  EXPECT_EQ(j[1]["templates"][0]["segments"], 2);

  r = test::runSegcat("templates show -t '" + path + "' chair");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ET 0-1: distance 0.400"), std::string::npos) << r.out;

  r = test::runSegcat("templates remove -t '" + path + "' door --template 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(loadTemplateStore(path).find("door")->templates.size(), 1u);
  r = test::runSegcat("templates remove -t '" + path + "' door");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(loadTemplateStore(path).find("door"), nullptr);
  EXPECT_EQ(loadTemplateStore(path).categories.size(), 1u);
}

TEST(TemplatesCli, BadInputIsAOneLineErrorAndTheFileStays) {
  test::TempDir dir;
  const std::string path = makeStore(dir);
  auto r = test::runSegcat("templates remove -t '" + path + "' fridge");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no category 'fridge' (the store has: door, chair)"), std::string::npos)
      << r.err;
  r = test::runSegcat("templates show -t '" + path + "' door --template 5");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("has no template 5"), std::string::npos) << r.err;

  const auto broken = dir / "broken.json";
  {
    std::ofstream out(broken);
    out << "{\"format\": \"segcat-templates\", \"version\": 1, \"categories\": [";
  }
  const std::string before = test::readFile(broken);
  r = test::runSegcat("templates remove -t '" + broken.string() + "' door");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(broken.string() + ": not valid JSON"), std::string::npos) << r.err;
  EXPECT_EQ(test::readFile(broken), before);
  r = test::runSegcat("templates list -t '" + (dir / "missing.json").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no such template store"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace segcat
