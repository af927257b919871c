#include "levelset/obj_loader.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace terracut {

namespace {

[[noreturn]] void fail(const std::string& name, long line, const std::string& msg) {
  throw Error(name + ":" + std::to_string(line) + ": " + msg);
}

// Splits on blanks; OBJ has no quoting.
std::vector<std::string> tokens(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream ss(s);
  std::string t;
  while (ss >> t) out.push_back(t);
  return out;
}

/// The largest vertex coordinate [m]: the bound every number of a scene keeps (scene/schema.h
/// kMaxMagnitude, docs/hostile_input.md), so that no product of two of them overflows. A
/// plate's top moved to 1e15 m carved 1.9x the volume of the 0.76 m plate (its distances lost
/// their digits), and at 1e160 the carve read a NaN motion.
constexpr double kMaxObjCoordinate = 1e12;

double parseDouble(const std::string& t, const std::string& name, long line) {
  // strtod accepts what exporters write (1e-3, -0, inf is rejected below).
  const char* b = t.c_str();
  char* e = nullptr;
  const double v = std::strtod(b, &e);
  if (e == b || *e != '\0' || !std::isfinite(v)) fail(name, line, "bad number '" + t + "'");
  if (std::abs(v) > kMaxObjCoordinate) fail(name, line, "coordinate '" + t + "' is beyond +-1e12 m");
  return v;
}

// Position index of one face corner ("a", "a/b", "a//c", "a/b/c") as a 0-based index.
int parseCorner(const std::string& t, long nverts, const std::string& name, long line) {
  const std::string a = t.substr(0, t.find('/'));
  long idx = 0;
  const auto [ptr, ec] = std::from_chars(a.data(), a.data() + a.size(), idx);
  if (ec != std::errc() || ptr != a.data() + a.size() || a.empty())
    fail(name, line, "bad face index '" + t + "'");
  if (idx == 0) fail(name, line, "face index 0 (OBJ indices start at 1)");
  const long zero_based = idx > 0 ? idx - 1 : nverts + idx;
  if (zero_based < 0 || zero_based >= nverts)
    fail(name, line, "face index " + std::to_string(idx) + " out of range (" +
                         std::to_string(nverts) + " vertices defined so far)");
  return int(zero_based);
}

}  // namespace

ObjMesh parseObj(std::istream& in, const std::string& name) {
  ObjMesh mesh;
  std::string raw;
  long lineno = 0;
  while (std::getline(in, raw)) {
    ++lineno;
    const long first_line = lineno;
    // Line continuation: a trailing backslash joins the next physical line.
    while (!raw.empty() && (raw.back() == '\\' || raw.back() == '\r')) {
      if (raw.back() == '\r') { raw.pop_back(); continue; }
      raw.pop_back();
      std::string next;
      if (!std::getline(in, next)) break;
      ++lineno;
      raw += ' ' + next;
    }
    const size_t hash = raw.find('#');
    if (hash != std::string::npos) raw.resize(hash);
    const std::vector<std::string> tok = tokens(raw);
    if (tok.empty()) continue;
    if (tok[0] == "v") {
      // "v x y z [w]" and the common "v x y z r g b" vertex-colour extension: use x y z.
      if (tok.size() < 4) fail(name, first_line, "vertex needs 3 coordinates");
      mesh.vertices.emplace_back(parseDouble(tok[1], name, first_line),
                                 parseDouble(tok[2], name, first_line),
                                 parseDouble(tok[3], name, first_line));
    } else if (tok[0] == "f") {
      if (tok.size() < 4) fail(name, first_line, "face needs at least 3 corners");
      const long nv = long(mesh.vertices.size());
      std::vector<int> idx;
      idx.reserve(tok.size() - 1);
      for (size_t i = 1; i < tok.size(); ++i) idx.push_back(parseCorner(tok[i], nv, name, first_line));
      for (size_t i = 1; i + 1 < idx.size(); ++i) mesh.triangles.emplace_back(idx[0], idx[i], idx[i + 1]);
    }
    // Everything else is appearance or grouping: not needed for a signed distance.
  }
  if (in.bad()) fail(name, lineno, "read error");
  if (mesh.triangles.empty()) throw Error(name + ": no faces (an OBJ mesh needs 'f' lines)");
  return mesh;
}

ObjCounts countObj(const std::string& path) {
  ObjCounts c;
  std::ifstream f(path, std::ios::binary);
  if (!f) return c;
  c.readable = true;
  // Byte by byte (a hostile file may be one line of a gigabyte): the words of each record, a
  // record running on over a line that ends in a backslash (parseObj's continuation).
  enum class Kind { Unknown, Vertex, Face, Other };
  Kind kind = Kind::Unknown;  // set by the record's first word
  double words = 0.0;         // words in the current record
  size_t word_length = 0;     // bytes of the current word (0: between words)
  char first = 0;             // first byte of the record's first word
  char last = 0;              // the line's last byte other than '\r' so far
  bool comment = false;       // after a '#' on this line
  auto endWord = [&] {
    if (word_length > 0 && words == 1.0)
      kind = word_length == 1 && first == 'v' ? Kind::Vertex : word_length == 1 && first == 'f' ? Kind::Face : Kind::Other;
    word_length = 0;
  };
  auto endRecord = [&] {
    if (kind == Kind::Vertex) c.vertices += 1.0;
    if (kind == Kind::Face && words > 3.0) c.triangles += words - 3.0;  // (words - 1) corners, fan-triangulated
    kind = Kind::Unknown;
    words = 0.0;
  };
  std::vector<char> buf(size_t(1) << 16);
  while (f.read(buf.data(), std::streamsize(buf.size())) || f.gcount() > 0) {
    const size_t n = size_t(f.gcount());
    for (size_t i = 0; i < n; ++i) {
      const char ch = buf[i];
      if (ch == '\n') {
        endWord();
        // parseObj joins the next line when this one ends in a backslash (before its '\r's
        // are dropped, and before a '#' cuts the record short).
        if (last != '\\') endRecord();
        last = 0;
        comment = false;
        continue;
      }
      if (ch != '\r') last = ch;
      if (comment) continue;
      if (ch == '#') {  // the rest of the record is a comment (parseObj drops it)
        endWord();
        comment = true;
      } else if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f' || ch == '\\') {
        // What tokens() splits on; a backslash too (it ends a continued line; inside a word,
        // counting it as a separator counts more, never less).
        endWord();
      } else if (word_length++ == 0) {
        words += 1.0;
        if (words == 1.0) first = ch;
      }
    }
  }
  endWord();
  endRecord();
  return c;
}

ObjMesh loadObj(const std::string& path) {
  errno = 0;
  std::ifstream f(path);
  if (!f) {
    const int err = errno;  // the OS's reason ("Permission denied"), as the scene loader gives it
    throw Error(path + ": cannot open OBJ file" + (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
  return parseObj(f, path);
}

}  // namespace terracut
