// Canonical ego trajectories for `mhgame replay`: SHA-256, steps.csv parsing, divergence.
#include "replay/replay_trajectory.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mhgame::sim {

namespace {

constexpr std::uint32_t kK[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

std::uint32_t rotr(std::uint32_t x, int n) {
  return (x >> n) | (x << (32 - n));
}

void compress(std::uint32_t h[8], const unsigned char* block) {
  std::uint32_t w[64];
  for (int i = 0; i < 16; ++i)
    w[i] = (std::uint32_t{block[4 * i]} << 24) | (std::uint32_t{block[4 * i + 1]} << 16) |
           (std::uint32_t{block[4 * i + 2]} << 8) | std::uint32_t{block[4 * i + 3]};
  for (int i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
  for (int i = 0; i < 64; ++i) {
    const std::uint32_t s1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
    const std::uint32_t ch = (e & f) ^ (~e & g);
    const std::uint32_t t1 = k + s1 + ch + kK[i] + w[i];
    const std::uint32_t s0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
    const std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
    const std::uint32_t t2 = s0 + maj;
    k = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += k;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (ch != '\r') {
      cur += ch;
    }
  }
  out.push_back(cur);
  return out;
}

bool parseDouble(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

}  // namespace

std::string sha256Hex(const std::string& data) {
  std::uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                        0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  const auto* p = reinterpret_cast<const unsigned char*>(data.data());
  const std::size_t n = data.size();
  std::size_t i = 0;
  for (; i + 64 <= n; i += 64) compress(h, p + i);
  // Padding: 0x80, zeros, the message length in bits as a 64-bit big-endian number.
  unsigned char tail[128] = {};
  const std::size_t rest = n - i;
  for (std::size_t j = 0; j < rest; ++j) tail[j] = p[i + j];
  tail[rest] = 0x80;
  const std::size_t tail_len = rest + 1 + 8 <= 64 ? 64 : 128;
  const std::uint64_t bits = static_cast<std::uint64_t>(n) * 8;
  for (int j = 0; j < 8; ++j)
    tail[tail_len - 1 - static_cast<std::size_t>(j)] = static_cast<unsigned char>(bits >> (8 * j));
  compress(h, tail);
  if (tail_len == 128) compress(h, tail + 64);
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(64);
  for (std::uint32_t word : h)
    for (int shift = 28; shift >= 0; shift -= 4) out += hex[(word >> shift) & 0xf];
  return out;
}

TrajectoryRow canonicalRow(const std::array<double, 5>& values) {
  TrajectoryRow r;
  for (std::size_t i = 0; i < values.size(); ++i) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6f", values[i]);
    std::string cell = buf;
    if (cell.find_first_not_of("-0.") == std::string::npos && cell[0] == '-') cell.erase(0, 1);
    if (i) r.text += ',';
    r.text += cell;
    r.v[i] = std::strtod(cell.c_str(), nullptr);
  }
  return r;
}

std::vector<TrajectoryRow> readStepsTrajectory(const std::string& steps_csv) {
  std::ifstream in(steps_csv);
  if (!in) throw std::runtime_error("cannot read " + steps_csv);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(steps_csv + ": empty file (no header)");
  const auto header = splitCsv(line);
  const char* names[5] = {"t", "s", "d", "v_s", "v_d"};
  std::size_t col[5];
  for (int k = 0; k < 5; ++k) {
    col[k] = header.size();
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == names[k]) col[k] = c;
    if (col[k] == header.size())
      throw std::runtime_error(steps_csv + ":1: no column '" + names[k] + "' in the header");
  }
  std::vector<TrajectoryRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto cells = splitCsv(line);
    std::array<double, 5> v{};
    for (int k = 0; k < 5; ++k) {
      if (col[k] >= cells.size() || !parseDouble(cells[col[k]], v[static_cast<std::size_t>(k)]))
        throw std::runtime_error(steps_csv + ":" + std::to_string(line_no) + ": column '" +
                                 names[k] + "' is not a number");
    }
    rows.push_back(canonicalRow(v));
  }
  return rows;
}

std::vector<TrajectoryRow> readCanonicalTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::string line;
  if (!std::getline(in, line) || line != kTrajectoryHeader)
    throw std::runtime_error(path + ":1: expected the header '" + std::string(kTrajectoryHeader) +
                             "'");
  std::vector<TrajectoryRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    const auto cells = splitCsv(line);
    TrajectoryRow r;
    r.text = line;
    bool ok = cells.size() == 5;
    for (std::size_t k = 0; ok && k < 5; ++k) ok = parseDouble(cells[k], r.v[k]);
    if (!ok)
      throw std::runtime_error(path + ":" + std::to_string(line_no) +
                               ": expected five numbers t,s,d,v_s,v_d");
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string canonicalText(const std::vector<TrajectoryRow>& rows) {
  std::string out = std::string(kTrajectoryHeader) + "\n";
  out.reserve(out.size() + rows.size() * 56);
  for (const auto& r : rows) {
    out += r.text;
    out += '\n';
  }
  return out;
}

std::optional<std::size_t> firstDivergence(const std::vector<TrajectoryRow>& golden,
                                           const std::vector<TrajectoryRow>& now) {
  const std::size_t n = std::min(golden.size(), now.size());
  for (std::size_t i = 0; i < n; ++i)
    if (golden[i].text != now[i].text) return i;
  if (golden.size() != now.size()) return n;
  return std::nullopt;
}

}  // namespace mhgame::sim
