// Parameter ranges (docs/reliability.md "Parameter ranges"): every numeric parameter has one, the
// defaults lie inside, and a value outside is an Error naming the file and the parameter.
#include "segcat/config.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace segcat {
namespace {

// Every numeric leaf of `j` by its dotted key (per-category sigmas under matcher.sigma).
void numericKeys(const nlohmann::json& j, const std::string& path, std::vector<std::string>& out) {
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      std::string next = path.empty() ? key : path + "." + key;
      if (path == "matcher.category_sigma") next = "matcher.sigma";
      numericKeys(value, next, out);
    }
  } else if (j.is_array()) {
    if (!j.empty()) numericKeys(j.front(), path, out);
  } else if (j.is_number()) {
    out.push_back(path);
  }
}

std::string reasonOf(const nlohmann::json& j) {
  try {
    configFromJson(j, "c.json");
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "c.json");
    return e.reason();
  }
  return {};
}

TEST(ParameterRanges, EveryNumericParameterHasARangeHoldingItsDefault) {
  const nlohmann::json ranges = parameterRanges();
  std::vector<std::string> keys;
  numericKeys(configToJson(Config{}), "", keys);
  ASSERT_GT(keys.size(), 100u);
  for (const std::string& key : keys) {
    EXPECT_TRUE(ranges.contains(key)) << key << " has no range in src/pipeline/config.cpp";
  }
  EXPECT_NO_THROW(checkParameterRanges(Config{}, "defaults"));
  // No range for a parameter that does not exist.
  for (const auto& [key, range] : ranges.items()) {
    EXPECT_NE(std::find(keys.begin(), keys.end(), key), keys.end()) << key;
    EXPECT_LE(range[0].get<double>(), range[1].get<double>()) << key;
  }
}

TEST(ParameterRanges, ValuesOutsideAreErrorsNamingTheParameter) {
  EXPECT_EQ(reasonOf({{"segmenter", {{"threads", 100000}}}}),
            "parameter 'segmenter.threads' must be in [1, 256], got 100000");
  EXPECT_EQ(reasonOf({{"tracker", {{"history", 1000000000}}}}),
            "parameter 'tracker.history' must be in [1, 1000], got 1000000000");
  EXPECT_EQ(reasonOf({{"segmenter", {{"k", -1}}}}),
            "parameter 'segmenter.k' must be in [0, 1000000], got -1");
  EXPECT_EQ(reasonOf({{"features", {{"min_abs_cos", 5}}}}),
            "parameter 'features.min_abs_cos' must be in [0, 1], got 5");
  EXPECT_EQ(reasonOf({{"object_map", {{"picture_size", 1000000}}}}),
            "parameter 'object_map.picture_size' must be in [200, 8192], got 1000000");
  EXPECT_EQ(reasonOf({{"motion", {{"odometry_iterations", {7, -1, 7}}}}}),
            "parameter 'motion.odometry_iterations' must be in [0, 1000], got -1");
  EXPECT_EQ(reasonOf({{"matcher", {{"category_sigma", {{"door", {{"sigma_scale", -2.0}}}}}}}}),
            "parameter 'matcher.category_sigma.door.sigma_scale' must be in [0, 1000000], got -2");
  EXPECT_EQ(reasonOf({{"segmenter", {{"threads", 256}}}}), "");  // the bound itself is fine
}

TEST(ParameterRanges, AConfigFileOutsideTheRangesIsAnErrorNamingTheFile) {
  const test::TempDir tmp;
  std::ofstream(tmp / "c.json") << R"({"synth": {"width": 0}})";
  try {
    loadConfig((tmp / "c.json").string());
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (tmp / "c.json").string() + ": parameter 'synth.width' must be in [16, 8192], got 0");
  }
}

}  // namespace
}  // namespace segcat
