// libFuzzer entry of the scene_loader harness (fuzz/harnesses.h). Build and run: README, "Hard cases,
// sanitizers and fuzzing".
#include "harnesses.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return terracut::fuzz::sceneLoader(data, size); }
