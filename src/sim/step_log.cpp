#include "sim/step_log.h"

#include <string>

#include "core/error.h"

namespace terracut {

namespace {

// v.dump(1) as it appears nested `level` objects deep: every line after the first indented
// by `level` spaces (JSON strings hold no raw newline, so every '\n' is a line break).
std::string nested(const nlohmann::json& v, int level) {
  const std::string flat = v.dump(1);
  std::string out;
  out.reserve(flat.size() + flat.size() / 8);
  for (char ch : flat) {
    out += ch;
    if (ch == '\n') out.append(static_cast<size_t>(level), ' ');
  }
  return out;
}

}  // namespace

StepLogWriter::StepLogWriter(const std::filesystem::path& path, const nlohmann::json& meta)
    : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) throw Error("cannot write " + path.string());
  out_ << "{\n \"meta\": " << nested(meta, 1) << ",\n \"steps\": [";
}

void StepLogWriter::append(const nlohmann::json& record) {
  out_ << (count_ == 0 ? "\n  " : ",\n  ") << nested(record, 2);
  ++count_;
}

void StepLogWriter::finish() {
  out_ << (count_ == 0 ? "]" : "\n ]") << "\n}\n";
  out_.close();
  if (!out_) throw Error("cannot write " + path_.string());
}

}  // namespace terracut
