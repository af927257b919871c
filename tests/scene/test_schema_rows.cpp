// The key table is the one declaration of every scene key (docs/scene_keys.md): each row's
// default is the member of a default-constructed Scene, the degree keys convert exactly
// once, and every key that resolvedJson writes survives load -> write -> load with a
// non-default value (issue 15 item 6: no key skipped).
#include <doctest/doctest.h>

#include <cmath>
#include <set>
#include <string>

#include "scene/scene.h"
#include "scene/schema.h"

using namespace terracut;
using nlohmann::json;

namespace {

const std::string kScenes = std::string(TERRACUT_TEST_DATA) + "/scenes";

// Set doc at a dotted path without arrays, creating objects.
void put(json& doc, const std::string& path, const json& v) {
  json* node = &doc;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    node = &(*node)[path.substr(start, dot == std::string::npos ? std::string::npos : dot - start)];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  *node = v;
}

const json* at(const json& doc, const std::string& path) {
  const json* node = &doc;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

// A value of the row's kind, inside its range, different from its default. Arrays and
// paths: small valid examples (the element keys are covered through them).
json nonDefault(const schema::Key& k) {
  using schema::Kind;
  const json& d = k.default_value;
  auto number = [&](double def) {
    if (k.has_range && std::isfinite(k.lo) && std::isfinite(k.hi)) {
      const double x = k.lo + 0.37 * (k.hi - k.lo);
      return x == def ? k.lo + 0.61 * (k.hi - k.lo) : x;
    }
    const double x = def + 0.37;
    return k.has_range && !(x > k.lo) ? k.lo + 1.37 : x;
  };
  switch (k.kind) {
    case Kind::Number: return number(d.is_number() ? d.get<double>() : 0.0);
    case Kind::Integer: {
      const int def = d.get<int>();
      const bool up_ok = !k.has_range || def + 1 <= k.hi;
      return up_ok ? def + 1 : def - 1;
    }
    case Kind::Boolean: return !d.get<bool>();
    case Kind::String: return d.get<std::string>() + " changed";
    case Kind::Enum:
      for (const std::string& c : k.choices)
        if (c != d.get<std::string>()) return c;
      return d;
    case Kind::Vec2:
    case Kind::Vec3: {
      json v = d;
      // A lower corner moves down (it must stay below its upper corner), the rest up.
      for (auto& c : v) c = k.name() == "min" ? c.get<double>() - 0.37 : number(c.get<double>());
      return v;
    }
    case Kind::Path:
      return "assets/wedge.obj";  // loading only checks that the file exists
    case Kind::ObjectArray:
      if (k.path == "tool.motion.keyframes") {
        return json::parse(R"([{"t": 0.25, "pose": {"position": [1, 2, -0.25], "quat": [1, 0, 0, 0]}},
                               {"t": 1.5, "pose": {"position": [3, 2, -0.5], "quat": [0.8, 0, 0.6, 0]}}])");
      }
      return json::parse(R"([{"pivot": [0.5, 0, 3], "axis": [0, -1, 0],
                              "rates": [{"t": 0, "rate_deg_s": 6.5}, {"t": 3.5, "rate_deg_s": 0}]},
                             {"pivot": [4, 0, 1.5], "axis": [0, 0.6, 0.8], "rates": [{"t": 0.5, "rate_deg_s": -15}]}])");
    default: return json();
  }
}

// A document in which row k applies and holds `value`: its discriminator set to the row's
// type, and the required keys of the chosen types given.
json docFor(const schema::Key& k, const json& value) {
  json doc = json::object();
  if (!k.when_key.empty()) put(doc, k.when_key, k.when_values.back());
  put(doc, k.path, value);
  for (const schema::Key& r : schema::keys()) {
    if (r.required && !schema::isElement(r) && schema::applies(r, doc) && !at(doc, r.path)) {
      put(doc, r.path, nonDefault(r));
    }
  }
  return doc;
}

}  // namespace

TEST_CASE("every row's default is its member in a default-constructed Scene") {
  int bound = 0;
  for (const schema::Key& k : schema::keys()) {
    CAPTURE(k.path);
    if (schema::isElement(k) || k.kind == schema::Kind::Object) continue;
    // A constant default outside the arrays can only come from the struct (through `get`).
    if (!k.default_value.is_null()) REQUIRE(k.get);
    if (!k.get || k.required || k.kind == schema::Kind::ObjectArray) continue;
    // A default derived from other keys (particles.density = soil.gamma / |gravity|) has no
    // constant; tests/sim/test_particle_density.cpp checks it.
    if (k.derive) {
      CHECK(k.default_value.is_null());
      CHECK(!k.default_text.empty());
      continue;
    }
    Scene d;
    if (!k.when_key.empty()) schema::find(k.when_key)->set(d, k.when_values.front(), "");
    CHECK(k.get(d) == k.default_value);
    ++bound;
  }
  CHECK(bound > 60);
}

TEST_CASE("degree keys round-trip exactly: deg -> rad -> deg") {
  for (const double deg : {35.0, 20.0, 0.0, 89.0, 33.3, 17.7, 60.0, 45.0, 0.1, 12.345678, -6.1, 15.3}) {
    CAPTURE(deg);
    CHECK(schema::degFromRad(schema::radFromDeg(deg)) == deg);
  }
  // The struct default is exactly the radians of the documented degree default.
  CHECK(SoilParams{}.phi == schema::radFromDeg(35.0));
  CHECK(SoilParams{}.delta == schema::radFromDeg(20.0));
  CHECK(schema::find("soil.phi_deg")->default_value.get<double>() == 35.0);
  CHECK(schema::find("soil.delta_deg")->default_value.get<double>() == 20.0);
  const Scene s = loadSceneJson(json::parse(R"({"soil": {"phi_deg": 35, "delta_deg": 20}})"), "");
  CHECK(s.soil.phi == SoilParams{}.phi);
  CHECK(s.soil.delta == SoilParams{}.delta);
}

TEST_CASE("every written key round-trips with a non-default value") {
  std::set<std::string> covered;
  for (const schema::Key& k : schema::keys()) {
    if (!k.get || schema::isElement(k)) continue;
    CAPTURE(k.path);
    const json value = nonDefault(k);
    REQUIRE(!value.is_null());
    const json doc = docFor(k, value);
    const Scene a = loadSceneJson(doc, kScenes);
    const json r1 = resolvedJson(a);
    const json* got = at(r1, k.path);
    REQUIRE(got != nullptr);
    if (k.kind == schema::Kind::Path) {
      const std::string p = got->get<std::string>();
      CHECK(p.size() > value.get<std::string>().size());
      CHECK(p.compare(p.size() - value.get<std::string>().size(), std::string::npos, value.get<std::string>()) == 0);
    } else {
      CHECK(*got == value);
    }
    if (!k.default_value.is_null()) CHECK(*got != k.default_value);
    // Write, reload (from elsewhere: asset paths are absolute now), write again: identical.
    const json r2 = resolvedJson(loadSceneJson(json::parse(r1.dump(2)), "/somewhere/else"));
    CHECK(r2 == r1);
    covered.insert(k.path);
  }
  // The keys the earlier round trip skipped (issue 15 item 6) are among them.
  for (const char* p : {"tool.motion.drive_torque", "tool.motion.hold_weight", "tool.motion.lock_rotation",
                        "particles.rolling_friction", "particles.spawn_gap", "particles.spawn_layers",
                        "particles.solver_iterations", "particles.substeps", "tool.motion.keyframes",
                        "tool.motion.joints", "terrain.path", "tool.shape.path"}) {
    CAPTURE(p);
    CHECK(covered.count(p) == 1);
  }
  CHECK(covered.size() > 70);
}
