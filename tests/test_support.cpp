#include "test_support.hpp"

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

namespace segcat::test {

std::filesystem::path sharedDataDir() {
  if (const char* env = std::getenv("SEGCAT_SHARED_DATA"); env != nullptr && *env != '\0') {
    return std::filesystem::exists(env) ? std::filesystem::path(env) : std::filesystem::path();
  }
  const auto dir = std::filesystem::path(SEGCAT_SOURCE_DIR) / ".." / "shared" / "data";
  return std::filesystem::exists(dir) ? std::filesystem::canonical(dir) : std::filesystem::path();
}

TempDir::TempDir() {
  std::random_device rd;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string stem = info != nullptr ? std::string(info->name()) : std::string("segcat");
  for (char& c : stem) {
    if (c == '/') c = '_';
  }
  path_ =
      std::filesystem::temp_directory_path() / ("segcat-test-" + stem + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<nlohmann::json> readJsonLines(const std::filesystem::path& path) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(nlohmann::json::parse(line));
  }
  return lines;
}

int countFiles(const std::filesystem::path& dir) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

std::string shellQuote(const std::filesystem::path& p) {
  std::string quoted(1, '\'');  // appended: GCC 12 warns falsely on "'" + s + "'" (-Wrestrict)
  quoted.append(p.string()).push_back('\'');
  return quoted;
}

CommandResult runSegcat(const std::string& args) {
  TempDir tmp;
  const auto out = tmp / "stdout";
  const auto err = tmp / "stderr";
  const std::string cmd = std::string("'") + SEGCAT_BINARY + "' " + args + " </dev/null >'" +
                          out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = readFile(out);
  r.err = readFile(err);
  return r;
}

void paintGreyHalves(cv::Mat& color, int step, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int v = 0; v < color.rows; ++v) {
    for (int u = 0; u < color.cols; ++u) {
      const int g = (u < color.cols / 2 ? 120 : 120 + step) + noise(rng);
      color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
    }
  }
}

}  // namespace segcat::test
