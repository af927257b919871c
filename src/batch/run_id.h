// Stable identities for batch runs: a run's id comes from its overrides, so reruns and
// resumes find their folders; the resolved scene and the binary are hashed for --resume
// (docs/batch.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace terracut::batch {

/// The offset basis of every hash here. It is one digit short of FNV-1a-64's standard basis
/// (14695981039346656037): a slip of the first version, kept because the run ids of every
/// existing batch folder (and of results/studies/) follow from it, so that --resume and
/// `batch collect` keep finding their runs. The prime is the standard 1099511628211.
inline constexpr std::uint64_t kHashBasis = 1469598103934665603ULL;
/// FNV-1a, 64 bit (prime 1099511628211, basis kHashBasis by default), of a byte string (not
/// cryptographic: identities, not security).
std::uint64_t fnv1a64(const std::string& bytes, std::uint64_t seed = kHashBasis);
/// 16 lower-case hex digits.
std::string hex64(std::uint64_t h);
/// The run id: "r" + 12 hex digits of the hash of the canonical (key-sorted, compact) JSON of
/// the overrides; with repeats > 1 the repeat index is appended ("-2"). The same overrides
/// always give the same id, in whatever order the plan listed them.
std::string runId(const nlohmann::json& overrides, int repeat, int repeats);
/// Hash of a file's bytes (the binary identity of --resume). Throws Error when unreadable.
std::string fileHash(const std::filesystem::path& path);
/// Path of the running executable (/proc/self/exe).
std::filesystem::path selfExe();

}  // namespace terracut::batch
