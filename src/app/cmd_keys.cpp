// `terracut keys [--markdown]`: every scene key with its type, unit, default, allowed values
// and meaning, from the same table the loader validates against (docs/scene_keys.md is this
// command's markdown output).
#include <cstdio>
#include <memory>
#include <string>

#include "app/cli_support.h"
#include "app/commands.h"
#include "scene/scene.h"
#include "scene/schema.h"

namespace terracut::app {

void addKeysCommand(CLI::App& root, int& exit_code) {
  auto markdown = std::make_shared<bool>(false);
  CLI::App* cmd = root.add_subcommand("keys", "Print every scene file key with its type, unit, default and meaning.");
  cmd->add_flag("--markdown", *markdown, "print the table of docs/scene_keys.md");
  cmd->callback([markdown, &exit_code] {
    runCommand("keys", exit_code, [&] {
      const std::string text = *markdown ? sceneKeysMarkdown() : schema::plainText();
      writeStdout(text);
      return 0;
    });
  });
}

}  // namespace terracut::app
