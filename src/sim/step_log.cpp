#include "sim/step_log.h"

#include <cerrno>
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

// errno is cleared before each stream operation and read right after a failure: the
// stream's write(2) or close(2) set it (libstdc++'s filebuf calls nothing else in between).
StepLogWriter::StepLogWriter(const std::filesystem::path& path, const nlohmann::json& meta) : path_(path) {
  errno = 0;
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) {
    const int err = errno;
    throw OutputError("cannot create " + path.string() + ": " + osReason(err));
  }
  out_ << "{\n \"meta\": " << nested(meta, 1) << ",\n \"steps\": [";
  check("");
}

void StepLogWriter::check(const char* when) {
  if (out_) return;
  const int err = errno;
  throw OutputError("cannot write " + path_.string() + when + ": " + osReason(err));
}

void StepLogWriter::append(const nlohmann::json& record) {
  const std::string text = nested(record, 2);
  errno = 0;
  out_ << (count_ == 0 ? "\n  " : ",\n  ") << text;
  check("");  // at once: a full disk stops the run at the step that found it
  ++count_;
}

void StepLogWriter::finish() {
  errno = 0;
  out_ << (count_ == 0 ? "]" : "\n ]") << "\n}\n";
  out_.flush();
  check("");
  errno = 0;
  out_.close();
  check(" (on close)");
}

}  // namespace terracut
