// The command line as delivered (issue 18): .vdb metadata read back by OpenVDB's own tools,
// --version, the examples of every --help, shell completion and the man page.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }

/// The value of the first "  key: value" line of `text` (vdb_print -l lists metadata that way).
std::string field(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find_first_not_of(' ');
    if (at != std::string::npos && line.compare(at, key.size() + 2, key + ": ") == 0)
      return line.substr(at + key.size() + 2);
  }
  return "";
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

/// "10.0.1", "2.7.0+dfsg-2", "1:9.0-4+b1" -> {10, 0, 1}, {2, 7, 0}, {9, 0}: the upstream numbers.
std::vector<long> versionNumbers(std::string v) {
  if (size_t colon = v.find(':'); colon != std::string::npos) v = v.substr(colon + 1);  // epoch
  v = v.substr(0, v.find_first_not_of("0123456789."));
  std::vector<long> out;
  std::istringstream in(v);
  for (std::string part; std::getline(in, part, '.');)
    if (!part.empty()) out.push_back(std::stol(part));
  return out;
}
bool sameVersion(std::vector<long> a, std::vector<long> b) {  // 9.0 == 9.0.0
  while (a.size() < b.size()) a.push_back(0);
  while (b.size() < a.size()) b.push_back(0);
  return !a.empty() && a == b;
}
/// The commands listed under "Subcommands:" in `sdfkit --help` (so a new command is covered).
std::vector<std::string> subcommands() {
  std::vector<std::string> out;
  bool in = false;
  for (const std::string& line : lines(run("--help").out)) {
    if (line.rfind("Subcommands:", 0) == 0) { in = true; continue; }
    if (!in) continue;
    if (line.empty() || line[0] != ' ') break;
    std::istringstream words(line);
    std::string name;
    words >> name;
    out.push_back(name);
  }
  return out;
}

/// The lines of the "Examples" section of a help text, without their indentation.
std::vector<std::string> examples(const std::string& help) {
  std::vector<std::string> out;
  bool in = false;
  for (const std::string& line : lines(help)) {
    if (line.rfind("Examples", 0) == 0) { in = true; continue; }
    if (!in) continue;
    if (line.empty()) break;
    out.push_back(line.substr(line.find_first_not_of(' ')));
  }
  return out;
}

/// A fresh folder with `data` (the source's data/) and `bin/sdfkit` (the built executable), in
/// which an example runs as written: inputs from data/, outputs into the folder.
std::string exampleFolder(const std::string& name) {
  const std::string dir = test::tmpPath("examples-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir + "/bin");
  fs::create_directory_symlink(std::string(SDFKIT_SOURCE_DIR) + "/data", dir + "/data");
  fs::create_symlink(SDFKIT_BINARY, dir + "/bin/sdfkit");
  return dir;
}

/// Single quotes for sh.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

// Every command's --help has the exit codes and ends with examples, and every example runs
// (exit 0) as written, from a folder laid out as the source folder, with its outputs written there.
TEST(Help, EveryCommandEndsWithExamplesThatRunAndTheExitCodes) {
  const std::vector<std::string> commands = subcommands();
  ASSERT_GE(commands.size(), 7u);  // mesh sample info render check eval query at least
  for (const std::string& c : commands) {
    SCOPED_TRACE(c);
    Result h = run(c + " --help");
    ASSERT_EQ(h.code, 0) << h.err;
    const std::vector<std::string> ex = examples(h.out);
    EXPECT_GE(ex.size(), 2u) << h.out;
    EXPECT_TRUE(std::any_of(ex.begin(), ex.end(), [&](const std::string& e) {
      return e.find("sdfkit " + c + " ") != std::string::npos;  // examples of this command
    })) << h.out;
    const size_t exitAt = h.out.find("Exit codes: 0 ok, 1 check failed");
    EXPECT_NE(exitAt, std::string::npos) << h.out;
    EXPECT_LT(exitAt, h.out.find("Examples"));
    // the help ends with the examples: its last line is the last one
    std::string tail = h.out.substr(0, h.out.find_last_not_of("\n") + 1);
    tail = tail.substr(tail.rfind('\n') + 1);
    EXPECT_EQ(tail, "  " + ex.back()) << h.out;
    EXPECT_NE(h.out.find("2 bad input", exitAt), std::string::npos);
    EXPECT_NE(h.out.find("4 internal error", exitAt), std::string::npos);
    const std::string dir = exampleFolder(c);
    for (const std::string& e : ex) {
      SCOPED_TRACE(e);
      EXPECT_NE(e.find("sdfkit "), std::string::npos);
      Result r = test::runCommand("cd " + quoted(dir) + " && PATH=" + quoted(dir + "/bin") + ":\"$PATH\" sh -c " +
                                  quoted(e) + " >/dev/null");
      EXPECT_EQ(r.code, 0) << r.err;
    }
  }
}

namespace {

/// The option names of a --help text: the first word of each line of its "Options:" section,
/// split at commas, without CLI11's "{false}" default markers ("--reuse,--no-reuse{false}").
std::vector<std::string> helpOptions(const std::string& help) {
  std::vector<std::string> out;
  bool in = false;
  for (const std::string& line : lines(help)) {
    if (line == "Options:") { in = true; continue; }
    if (!in) continue;
    if (line.empty() || line[0] != ' ') break;
    std::istringstream words(line);
    std::string first;
    words >> first;
    if (first.empty() || first[0] != '-') continue;  // a wrapped description
    std::istringstream names(first);
    for (std::string n; std::getline(names, n, ',');) out.push_back(n.substr(0, n.find('{')));
  }
  return out;
}

/// The words bash's completion offers for the command line `words` (the last one is being
/// completed), with `sdfkit completion bash` sourced, in the folder `dir`.
std::vector<std::string> bashCompletes(const std::vector<std::string>& words, const std::string& dir) {
  std::string array;
  for (const std::string& w : words) array += " " + quoted(w);
  const std::string script = "cd " + quoted(dir) + " && source <(" + std::string(SDFKIT_BINARY) +
                             " completion bash) && COMP_WORDS=(" + array + ") && COMP_CWORD=" +
                             std::to_string(words.size() - 1) + " && _sdfkit && printf '%s\\n' \"${COMPREPLY[@]}\"";
  Result r = test::runCommand("bash -c " + quoted(script));
  EXPECT_EQ(r.code, 0) << r.err;
  std::vector<std::string> out;
  for (const std::string& l : lines(r.out))
    if (!l.empty()) out.push_back(l);
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> sorted(std::vector<std::string> v) {
  std::sort(v.begin(), v.end());
  return v;
}
}  // namespace

// The bash script registers itself for sdfkit, and completes what --help lists: the commands,
// each command's options, the values of an option with a fixed set, file names for inputs and
// text values, nothing for numbers.
TEST(Completion, BashCompletesCommandsOptionsValuesAndFiles) {
  Result reg = test::runCommand("bash -c " + quoted("source <(" + std::string(SDFKIT_BINARY) +
                                                    " completion bash) && complete -p sdfkit"));
  ASSERT_EQ(reg.code, 0) << reg.err;
  EXPECT_NE(reg.out.find("-F _sdfkit sdfkit"), std::string::npos) << reg.out;

  const std::string dir = test::tmpPath("completion");
  fs::create_directories(dir);
  test::writeFile(dir + "/scene.json", "{}");
  test::writeFile(dir + "/scout.glb", "");
  test::writeFile(dir + "/other.txt", "");

  EXPECT_EQ(bashCompletes({"sdfkit", "me"}, dir), (std::vector<std::string>{"merge", "mesh"}));
  EXPECT_EQ(bashCompletes({"sdfkit", "qu"}, dir), std::vector<std::string>{"query"});
  std::vector<std::string> all = bashCompletes({"sdfkit", ""}, dir);
  for (const std::string& c : subcommands()) EXPECT_TRUE(std::binary_search(all.begin(), all.end(), c)) << c;
  for (const std::string& c : subcommands()) {
    SCOPED_TRACE(c);
    const std::vector<std::string> offered = bashCompletes({"sdfkit", c, "-"}, dir);
    const std::vector<std::string> listed = helpOptions(run(c + " --help").out);
    EXPECT_FALSE(listed.empty());
    EXPECT_EQ(offered, sorted(listed));
  }
  EXPECT_EQ(bashCompletes({"sdfkit", "mesh", "x.json", "--meth"}, dir), std::vector<std::string>{"--method"});
  // The choices that --help prints as TEXT:{vdb,mc,dc}.
  EXPECT_EQ(bashCompletes({"sdfkit", "mesh", "x.json", "--method", ""}, dir), sorted({"vdb", "mc", "dc"}));
  EXPECT_EQ(bashCompletes({"sdfkit", "mesh", "x.json", "--method", "d"}, dir), std::vector<std::string>{"dc"});
  EXPECT_EQ(bashCompletes({"sdfkit", "eval", "x.json", "--format", ""}, dir), sorted({"csv", "json"}));
  // Inputs and text values: file names.
  EXPECT_EQ(bashCompletes({"sdfkit", "mesh", "sc"}, dir), sorted({"scene.json", "scout.glb"}));
  EXPECT_EQ(bashCompletes({"sdfkit", "render", "scene.json", "-o", "ot"}, dir), std::vector<std::string>{"other.txt"});
  // Numbers: nothing.
  EXPECT_TRUE(bashCompletes({"sdfkit", "mesh", "scene.json", "--resolution", ""}, dir).empty());
  // A positional with a fixed set (query's kind) offers it besides file names.
  EXPECT_EQ(bashCompletes({"sdfkit", "query", "scene.json", "sh"}, dir), std::vector<std::string>{"shape-cast"});
  EXPECT_EQ(bashCompletes({"sdfkit", "completion", "z"}, dir), std::vector<std::string>{"zsh"});
}

// The zsh script parses (zsh -n), and sourced after compinit it registers _sdfkit for sdfkit.
// It lists every command and, for each, every option of its --help.
TEST(Completion, ZshScriptParsesAndRegisters) {
  const std::string script = test::tmpPath("_sdfkit");
  Result gen = run("completion zsh > " + script);
  ASSERT_EQ(gen.code, 0) << gen.err;
  if (test::runCommand("command -v zsh").code != 0) GTEST_SKIP() << "zsh is not installed (scripts/install-deps.sh installs it)";
  Result syntax = test::runCommand("zsh -n " + script);
  EXPECT_EQ(syntax.code, 0) << syntax.err;
  const std::string dump = test::tmpPath("zcompdump");
  Result reg = test::runCommand("zsh -fc " + quoted("autoload -U compinit && compinit -u -d " + dump + " && source " +
                                                    script + " && whence -w _sdfkit && print -r -- $_comps[sdfkit]"));
  ASSERT_EQ(reg.code, 0) << reg.err;
  EXPECT_EQ(reg.out, "_sdfkit: function\n_sdfkit\n");
  const std::string text = test::readFile(script);
  for (const std::string& c : subcommands()) {
    SCOPED_TRACE(c);
    EXPECT_NE(text.find("    '" + c + ":"), std::string::npos);
    const size_t at = text.find("    " + c + ")\n");
    ASSERT_NE(at, std::string::npos);
    const std::string block = text.substr(at, text.find(";;", at) - at);
    for (const std::string& o : helpOptions(run(c + " --help").out))
      EXPECT_TRUE(block.find("'" + o + "[") != std::string::npos || block.find("," + o + "}") != std::string::npos ||
                  block.find("{" + o + ",") != std::string::npos)
          << o;
  }
}

// The man page (`sdfkit man`, installed as share/man/man1/sdfkit.1) renders through groff with
// every warning on (-ww) and through man -l without a message, and the rendered page documents
// every command and every option that the commands' --help lists, and the exit codes.
TEST(Man, RendersWithoutWarningsAndCoversTheHelp) {
  const std::string page = test::tmpPath("sdfkit.1");
  Result gen = run("man > " + page);
  ASSERT_EQ(gen.code, 0) << gen.err;
  Result g = test::runCommand("groff -man -Tutf8 -ww -z " + page);
  EXPECT_EQ(g.code, 0);
  EXPECT_EQ(g.err, "");
  Result m = test::runCommand("MANWIDTH=200 man -l " + page);
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(m.err, "");
  EXPECT_NE(m.out.find("SDFKIT(1)"), std::string::npos);
  for (const char* section : {"NAME", "SYNOPSIS", "DESCRIPTION", "COMMANDS", "EXIT STATUS"})
    EXPECT_NE(m.out.find(std::string("\n") + section + "\n"), std::string::npos) << section;
  const std::vector<std::string> text = lines(m.out);
  for (const std::string& c : subcommands()) {
    SCOPED_TRACE(c);
    const auto at = std::find(text.begin(), text.end(), "   " + c);  // the command's subsection
    ASSERT_NE(at, text.end());
    const auto next = std::find_if(at + 1, text.end(), [](const std::string& l) {
      return l.size() > 3 && l.compare(0, 3, "   ") == 0 && l[3] != ' ';  // the next subsection
    });
    std::string section;
    for (auto l = at; l != next; ++l) section += *l + "\n";
    for (const std::string& o : helpOptions(run(c + " --help").out))
      EXPECT_NE(section.find(o), std::string::npos) << o;
    EXPECT_NE(section.find("Examples"), std::string::npos);
  }
  for (const char* code : {"0", "1", "2", "3", "4"})
    EXPECT_NE(m.out.find(std::string("\n       ") + code + "      "), std::string::npos) << "exit code " << code;
}

// `--version`: "sdfkit X.Y.Z", then one "NAME VERSION" line per library, taken from the
// libraries' version macros at build time; each agrees with the version of the Debian package
// that installed the headers (dpkg, an independent source).
TEST(Version, PrintsTheLibraryVersionsAsDebianInstalledThem) {
  Result r = run("--version");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> l = lines(r.out);
  const std::vector<std::pair<std::string, std::string>> libs = {
      {"OpenVDB", "libopenvdb-dev"}, {"CGAL", "libcgal-dev"}, {"OpenMesh", "libopenmesh-dev"},
      {"tinygltf", "libtinygltf-dev"}, {"meshoptimizer", "libmeshoptimizer-dev"}, {"TBB", "libtbb-dev"},
      {"GLM", "libglm-dev"}};
  ASSERT_EQ(l.size(), 1 + libs.size()) << r.out;
  EXPECT_EQ(l[0], std::string("sdfkit ") + SDFKIT_VERSION);
  for (size_t i = 0; i < libs.size(); ++i) {
    SCOPED_TRACE(libs[i].first);
    ASSERT_EQ(l[i + 1].compare(0, libs[i].first.size() + 1, libs[i].first + " "), 0) << l[i + 1];
    const std::string ours = l[i + 1].substr(libs[i].first.size() + 1);
    Result d = test::runCommand("dpkg-query -W -f='${Version}' " + libs[i].second);
    ASSERT_EQ(d.code, 0) << d.err;
    EXPECT_TRUE(sameVersion(versionNumbers(ours), versionNumbers(d.out))) << ours << " vs Debian's " << d.out;
  }
}

// `sample` writes its metadata into the grid, and Debian's vdb_print (libopenvdb-tools, an
// independent reader) lists it: the version, the input's file name and the voxel size that the
// JSON report gives, in the units of the transform vdb_print also prints.
TEST(VdbMetadata, VdbPrintListsVersionSourceAndVoxelSize) {
  const std::string out = test::tmpPath("meta.vdb");
  Result s = run("sample " + test::scenePath("csg.json") + " -o " + out + " --resolution 40 --json");
  ASSERT_EQ(s.code, 0) << s.err;
  const double h = nlohmann::json::parse(s.out).at("voxel_size").get<double>();
  Result p = test::runCommand("vdb_print -l " + out);
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_EQ(field(p.out, "sdfkit_version"), SDFKIT_VERSION) << p.out;
  EXPECT_EQ(field(p.out, "sdfkit_source"), "csg.json") << p.out;  // the name, not the folder
  const std::string vs = field(p.out, "sdfkit_voxel_size");
  ASSERT_FALSE(vs.empty()) << p.out;
  EXPECT_NEAR(std::stod(vs), h, 1e-5 * h);  // vdb_print prints 6 significant digits
  EXPECT_NEAR(std::stod(field(p.out, "voxel size")), h, 1e-3 * h);  // the grid transform agrees
  EXPECT_EQ(field(p.out, "class"), "level set");
}

// A mesh input is named the same way, and the metadata keeps the bytes deterministic (no time
// stamps): two runs write the same file.
TEST(VdbMetadata, MeshSourceAndSameBytes) {
  const std::string mesh = test::tmpPath("ball.stl");
  ASSERT_EQ(run("mesh " + test::scenePath("blob.json") + " -o " + mesh + " --resolution 32").code, 0);
  const std::string a = test::tmpPath("a.vdb"), b = test::tmpPath("b.vdb");
  ASSERT_EQ(run("sample " + mesh + " -o " + a + " --resolution 24").code, 0);
  ASSERT_EQ(run("sample " + mesh + " -o " + b + " --resolution 24 --threads 1").code, 0);
  EXPECT_EQ(test::readFile(a), test::readFile(b));
  Result p = test::runCommand("vdb_print -l " + a);
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_EQ(field(p.out, "sdfkit_source"), "ball.stl") << p.out;
  EXPECT_EQ(field(p.out, "sdfkit_version"), SDFKIT_VERSION);
}

// OpenVDB's own renderer opens the file and draws the level set: a binary PPM of the asked size
// in which the model (csg.json's bounds are +-0.8 about the origin, the camera 4 units away)
// covers between 5 % and 95 % of the pixels (those that differ from the corner's background). vdb_render takes the format from the text after the path's first
// dot, so the output path has no dot in its folders (the test folder has none).
TEST(VdbMetadata, VdbRenderDrawsTheFile) {
  const std::string vdb = test::tmpPath("r.vdb"), img = test::tmpPath("r.ppm");
  ASSERT_EQ(run("sample " + test::scenePath("csg.json") + " -o " + vdb + " --resolution 40").code, 0);
  Result r = test::runCommand("vdb_render " + vdb + " " + img + " -res 64x48 -cpus 1 -translate 0,0,4 -lookat 0,0,0");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string ppm = test::readFile(img);
  ASSERT_EQ(ppm.compare(0, 13, "P6\n64 48\n255\n"), 0) << ppm.substr(0, 16);
  ASSERT_EQ(ppm.size(), 13u + 64 * 48 * 3);
  size_t model = 0;
  for (size_t i = 13; i < ppm.size(); i += 3) model += ppm.compare(i, 3, ppm, 13, 3) != 0;
  EXPECT_GT(model, 64 * 48 / 20);
  EXPECT_LT(model, 64 * 48 * 19 / 20);
}
