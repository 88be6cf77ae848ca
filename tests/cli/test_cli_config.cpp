#include "test_support.hpp"

#include <nlohmann/json.hpp>

#include <fstream>

namespace segcat {
namespace {

TEST(CliConfig, PrintsEveryParameterAsJson) {
  const auto r = test::runSegcat("config");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.is_object());
}

TEST(CliConfig, LoadsItsOwnOutputBack) {
  test::TempDir tmp;
  const auto first = test::runSegcat("config");
  ASSERT_EQ(first.exit_code, 0);
  std::ofstream(tmp / "c.json") << first.out;
  const auto second = test::runSegcat("config --config '" + (tmp / "c.json").string() + "'");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(nlohmann::json::parse(first.out), nlohmann::json::parse(second.out));
}

TEST(CliConfig, BrokenConfigFileIsAOneLineErrorNamingTheFile) {
  test::TempDir tmp;
  const auto file = (tmp / "broken.json").string();
  std::ofstream(file) << "{ \"segmenter\": ";
  const auto r = test::runSegcat("config --config '" + file + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not valid JSON"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(CliConfig, UnknownParameterIsRejected) {
  test::TempDir tmp;
  const auto file = (tmp / "typo.json").string();
  std::ofstream(file) << R"({"no_such_stage": {"x": 1}})";
  const auto r = test::runSegcat("config --config '" + file + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("unknown parameter 'no_such_stage'"), std::string::npos) << r.err;
}

TEST(CliConfig, MissingConfigFileIsAnError) {
  const auto r = test::runSegcat("config --config /nonexistent/segcat.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("/nonexistent/segcat.json: no such config file"), std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace segcat

namespace segcat {
namespace {

TEST(CliConfig, FloatParametersPrintShort) {
  const auto r = test::runSegcat("config");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("0000000"), std::string::npos) << "a float printed at double precision";
  EXPECT_EQ(nlohmann::json::parse(r.out)["segmenter"]["depth_threshold"].get<double>(), 0.05);
}

TEST(CliConfig, FractionalValueForAnIntegerParameterIsRejected) {
  test::TempDir tmp;
  const auto file = (tmp / "int.json").string();
  std::ofstream(file) << R"({"segmenter": {"D": 30.5}})";
  const auto r = test::runSegcat("config --config '" + file + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("'segmenter.D' should be an integer"), std::string::npos) << r.err;
}

TEST(CliConfig, LoadedValuesAreApplied) {
  test::TempDir tmp;
  const auto file = (tmp / "k.json").string();
  std::ofstream(file) << R"({"segmenter": {"depth_threshold": 0.08}})";
  const auto r = test::runSegcat("config --config '" + file + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["segmenter"]["depth_threshold"].get<double>(), 0.08);
  EXPECT_EQ(j["segmenter"]["D"].get<int>(), 30);  // untouched keys keep their defaults
}

}  // namespace
}  // namespace segcat
