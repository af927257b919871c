// `terracut keys [--markdown]`: every scene key with its type, unit, default, allowed values
// and meaning, from the same table the loader validates against (docs/scene_keys.md is this
// command's markdown output).
#include <cstdio>
#include <cstring>
#include <string>

#include "app/commands.h"
#include "core/error.h"
#include "scene/scene.h"
#include "scene/schema.h"

namespace terracut::app {

int cmdKeys(int argc, char** argv) {
  bool markdown = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--markdown")) {
      markdown = true;
    } else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf("usage: terracut keys [--markdown]\n"
                  "  print every scene file key with its type, unit, default and meaning;\n"
                  "  --markdown prints the table of docs/scene_keys.md\n");
      return 0;
    } else {
      throw Error(std::string("unknown option '") + argv[i] + "' (usage: terracut keys [--markdown])");
    }
  }
  const std::string text = markdown ? sceneKeysMarkdown() : schema::plainText();
  std::fwrite(text.data(), 1, text.size(), stdout);
  return 0;
}

}  // namespace terracut::app
