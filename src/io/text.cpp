// Text tables, numbers, names and warnings shared by every reader.
#include "io/detail.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <ctime>
#include <regex>
#include <string_view>

namespace segcat::io {

void Warnings::add(const std::string& message) {
  messages_.push_back(message);
  warn(message);
}

std::vector<TableRow> readTable(const fs::path& file, std::size_t max_bytes) {
  const std::string text = readInputFile(file.string(), max_bytes, "text file");
  std::vector<TableRow> rows;
  std::string_view rest(text);
  int number = 0;
  while (!rest.empty()) {
    const std::size_t end = rest.find('\n');
    std::string_view line = rest.substr(0, end);
    rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
    ++number;
    if (const auto hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    TableRow row;
    row.line = number;
    std::string field;
    for (const char c : line) {
      if (std::isspace(static_cast<unsigned char>(c)) != 0 || c == ',') {
        if (!field.empty()) row.fields.push_back(std::move(field));
        field.clear();
      } else {
        field.push_back(c);
      }
    }
    if (!field.empty()) row.fields.push_back(std::move(field));
    if (!row.fields.empty()) rows.push_back(std::move(row));
  }
  return rows;
}

double parseNumber(const std::string& token, const fs::path& file, int line) {
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || begin == end) {
    throw Error(file.string(),
                "line " + std::to_string(line) + ": '" + token + "' is not a number");
  }
  return value;
}

std::vector<double> readNumbers(const fs::path& file, std::size_t max_bytes) {
  std::vector<double> numbers;
  for (const TableRow& row : readTable(file, max_bytes)) {
    for (const std::string& field : row.fields)
      numbers.push_back(parseNumber(field, file, row.line));
  }
  return numbers;
}

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie])) != 0) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je])) != 0) ++je;
      // Compare digit runs by value: strip leading zeros, then longer is larger.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      if (const int c = a.compare(is, ie - is, b, js, je - js); c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return a.size() - i < b.size() - j;
  return a < b;  // equal under natural order ("01" vs "1"): fall back to plain order
}

std::optional<double> timestampFromName(const std::string& stem) {
  static const std::regex grabber(R"((\d{4})(\d{2})(\d{2})T(\d{2})(\d{2})(\d{2})(\.\d+)?)");
  std::smatch m;
  if (std::regex_search(stem, m, grabber)) {
    std::tm t{};
    t.tm_year = std::stoi(m[1]) - 1900;
    t.tm_mon = std::stoi(m[2]) - 1;
    t.tm_mday = std::stoi(m[3]);
    t.tm_hour = std::stoi(m[4]);
    t.tm_min = std::stoi(m[5]);
    t.tm_sec = std::stoi(m[6]);
    double seconds = static_cast<double>(timegm(&t));
    if (m[7].matched) seconds += std::stod(m[7].str());  // ".814212"
    return seconds;
  }
  // A plain decimal number with a fraction (TUM names files by their timestamp); "0001" is a frame
  // number, not a time.
  static const std::regex decimal(R"(\d+\.\d+)");
  if (std::regex_match(stem, decimal)) return std::stod(stem);
  return std::nullopt;
}

}  // namespace segcat::io
