#include "semnav/core/nav/movingai.h"

#include <charconv>
#include <fstream>
#include <sstream>

namespace semnav::nav {

namespace {

// Splits into lines, dropping a trailing '\r' from each.
std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> out;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    out.push_back(line);
    pos = end + 1;
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool ParseInt(std::string_view s, int& v) {
  s = Trim(s);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool ParseDouble(std::string_view s, double& v) {
  s = Trim(s);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIo, "cannot open " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

Result<TraversabilityGrid> ParseMovingAiMap(std::string_view text) {
  const auto lines = Lines(text);
  int width = -1, height = -1;
  size_t i = 0;
  for (; i < lines.size(); ++i) {
    const std::string_view l = Trim(lines[i]);
    if (l == "map") break;
    if (l.starts_with("height ")) {
      if (!ParseInt(l.substr(7), height)) return MakeError(ErrorCode::kCorrupt, "bad height line");
    } else if (l.starts_with("width ")) {
      if (!ParseInt(l.substr(6), width)) return MakeError(ErrorCode::kCorrupt, "bad width line");
    } else if (!l.starts_with("type ") && !l.empty()) {
      return MakeError(ErrorCode::kCorrupt, "unexpected map header line: " + std::string(l));
    }
  }
  if (i == lines.size()) return MakeError(ErrorCode::kCorrupt, "map header has no 'map' line");
  if (width <= 0 || height <= 0)
    return MakeError(ErrorCode::kCorrupt, "map header lacks a positive width/height");
  TraversabilityGrid g;
  g.width = width;
  g.height = height;
  g.resolution = 1.0;
  g.blocked.reserve(static_cast<size_t>(width) * height);
  for (int r = 0; r < height; ++r) {
    const size_t li = i + 1 + static_cast<size_t>(r);
    if (li >= lines.size() || lines[li].size() < static_cast<size_t>(width))
      return MakeError(ErrorCode::kCorrupt, "map row " + std::to_string(r) + " missing or short");
    for (int c = 0; c < width; ++c) {
      const char ch = lines[li][static_cast<size_t>(c)];
      g.blocked.push_back(ch == '.' || ch == 'G' ? 0 : 1);
    }
  }
  return g;
}

Result<std::vector<MovingAiProblem>> ParseMovingAiScenario(std::string_view text) {
  std::vector<MovingAiProblem> out;
  const auto lines = Lines(text);
  for (size_t li = 0; li < lines.size(); ++li) {
    const std::string_view l = lines[li];
    if (Trim(l).empty()) continue;
    if (li == 0 && Trim(l).starts_with("version")) continue;
    std::vector<std::string_view> f;
    size_t pos = 0;
    while (true) {
      const size_t tab = l.find('\t', pos);
      f.push_back(l.substr(pos, tab == std::string_view::npos ? std::string_view::npos : tab - pos));
      if (tab == std::string_view::npos) break;
      pos = tab + 1;
    }
    const std::string where = "scenario line " + std::to_string(li + 1);
    if (f.size() != 9) return MakeError(ErrorCode::kCorrupt, where + ": expected 9 tab-separated fields");
    MovingAiProblem p;
    p.map = std::string(f[1]);
    int sx, sy, gx, gy;
    if (!ParseInt(f[0], p.bucket) || !ParseInt(f[2], p.map_width) || !ParseInt(f[3], p.map_height) ||
        !ParseInt(f[4], sx) || !ParseInt(f[5], sy) || !ParseInt(f[6], gx) || !ParseInt(f[7], gy) ||
        !ParseDouble(f[8], p.optimal_length))
      return MakeError(ErrorCode::kCorrupt, where + ": malformed number");
    p.start = {sx, sy};
    p.goal = {gx, gy};
    out.push_back(std::move(p));
  }
  return out;
}

Result<TraversabilityGrid> LoadMovingAiMap(const std::string& path) {
  auto text = ReadFile(path);
  if (!text) return std::unexpected(text.error());
  auto m = ParseMovingAiMap(*text);
  if (!m) return MakeError(m.error().code, path + ": " + m.error().message);
  return m;
}

Result<std::vector<MovingAiProblem>> LoadMovingAiScenario(const std::string& path) {
  auto text = ReadFile(path);
  if (!text) return std::unexpected(text.error());
  auto s = ParseMovingAiScenario(*text);
  if (!s) return MakeError(s.error().code, path + ": " + s.error().message);
  return s;
}

}  // namespace semnav::nav
