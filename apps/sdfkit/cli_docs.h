#pragma once
// Texts generated from the CLI11 definition of the command line, so that they cannot drift
// from it: shell completion scripts (`sdfkit completion bash|zsh`) and the man page (`sdfkit man`).
#include <string>

namespace CLI {
class App;
}

namespace sdfkit::app {

/// A bash completion script: commands, each command's options, the values of options with a
/// fixed set (--method dc|mc|vdb), file names for inputs and option values. Defines the
/// function _sdfkit and registers it with `complete -F _sdfkit sdfkit`.
std::string bashCompletion(const CLI::App& app);
/// The same for zsh (#compdef sdfkit, _arguments per command).
std::string zshCompletion(const CLI::App& app);
/// A man page (roff, man(7) macros) from the help texts: synopsis, every command with its
/// arguments and options, examples and exit codes.
std::string manPage(const CLI::App& app);

}  // namespace sdfkit::app
