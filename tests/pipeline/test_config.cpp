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

// One field of one category's σ changes that field only: the other fields of the category and the
// other categories keep their tuned defaults (the whole map was replaced once, and the demo's
// doors were lost with it).
TEST(ConfigFile, OneCategorySigmaFieldLeavesTheOtherCategoriesAndFieldsAlone) {
  const Config defaults;
  const Config c = configFromJson(
      {{"matcher", {{"category_sigma", {{"chair", {{"use_sat", false}}}}}}}}, "c.json");
  ASSERT_EQ(c.matcher.category_sigma.size(), defaults.matcher.category_sigma.size());
  EXPECT_FALSE(c.matcher.sigmaFor("chair").use_sat);
  EXPECT_TRUE(defaults.matcher.sigmaFor("chair").use_sat);
  EXPECT_EQ(c.matcher.sigmaFor("chair").length_floor,
            defaults.matcher.sigmaFor("chair").length_floor);
  EXPECT_NE(defaults.matcher.sigmaFor("chair").length_floor, defaults.matcher.sigma.length_floor);
  for (const auto& [name, sigma] : defaults.matcher.category_sigma) {
    if (name == "chair") continue;
    EXPECT_EQ(nlohmann::json(c.matcher.sigmaFor(name)), nlohmann::json(sigma)) << name;
  }
}

// A config file is laid over the defaults as JSON (printed with the shortest decimals): reading
// nothing back must give every default bit for bit, in every stage.
TEST(ConfigFile, AnEmptyFileGivesEveryDefaultExactly) {
  const Config defaults;
  const Config read = configFromJson(nlohmann::json::object(), "c.json");
  EXPECT_EQ(nlohmann::json(read.segmenter), nlohmann::json(defaults.segmenter));
  EXPECT_EQ(nlohmann::json(read.synth), nlohmann::json(defaults.synth));
  EXPECT_EQ(nlohmann::json(read.features), nlohmann::json(defaults.features));
  EXPECT_EQ(nlohmann::json(read.tracker), nlohmann::json(defaults.tracker));
  EXPECT_EQ(nlohmann::json(read.motion), nlohmann::json(defaults.motion));
  EXPECT_EQ(nlohmann::json(read.matcher), nlohmann::json(defaults.matcher));
  EXPECT_EQ(nlohmann::json(read.learner), nlohmann::json(defaults.learner));
  EXPECT_EQ(nlohmann::json(read.object_map), nlohmann::json(defaults.object_map));
  EXPECT_EQ(nlohmann::json(read.label_learning), nlohmann::json(defaults.label_learning));
}

// null removes one category's σ (it then matches with matcher.sigma), or every category's.
TEST(ConfigFile, NullRemovesACategorySigmaOrAllOfThem) {
  const Config defaults;
  const Config one =
      configFromJson({{"matcher", {{"category_sigma", {{"chair", nullptr}}}}}}, "c.json");
  EXPECT_EQ(one.matcher.category_sigma.count("chair"), 0u);
  EXPECT_EQ(one.matcher.category_sigma.size(), defaults.matcher.category_sigma.size() - 1);
  EXPECT_EQ(nlohmann::json(one.matcher.sigmaFor("chair")), nlohmann::json(defaults.matcher.sigma));
  const Config none = configFromJson({{"matcher", {{"category_sigma", nullptr}}}}, "c.json");
  EXPECT_TRUE(none.matcher.category_sigma.empty());
  EXPECT_EQ(reasonOf({{"matcher", {{"sigma", nullptr}}}}), "'matcher.sigma' must be a JSON object");
}

// A category the user taught has no default σ: its fields start from matcher.sigma (the given
// one), and an unknown field in it is still an error.
TEST(ConfigFile, ATaughtCategoryGetsItsOwnSigmaFromTheGlobalOne) {
  const Config c = configFromJson({{"matcher",
                                    {{"sigma", {{"hue_floor", 20.0}}},
                                     {"category_sigma", {{"monitor", {{"use_hue", false}}}}}}}},
                                  "c.json");
  const TemplateParams& monitor = c.matcher.sigmaFor("monitor");
  EXPECT_FALSE(monitor.use_hue);
  EXPECT_EQ(monitor.hue_floor, 20.0);
  EXPECT_EQ(monitor.length_floor, Config{}.matcher.sigma.length_floor);
  EXPECT_EQ(c.matcher.sigma.hue_floor, 20.0);
  EXPECT_TRUE(c.matcher.sigma.use_hue);
  EXPECT_EQ(reasonOf({{"matcher", {{"category_sigma", {{"monitor", {{"hue_flor", 1.0}}}}}}}}),
            "unknown parameter 'matcher.category_sigma.monitor.hue_flor' (see `segcat config`)");
  EXPECT_EQ(reasonOf({{"matcher", {{"category_sigma", {{"monitor", 3}}}}}}),
            "'matcher.category_sigma.monitor' must be a JSON object");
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
