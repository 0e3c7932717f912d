#pragma once
// Atomic output: every file sdfkit writes goes to a temporary file in the target's
// folder and is renamed over the target only when complete. A failed or killed run
// never leaves a partial file at the target path and never damages an existing one.
#include <functional>
#include <string>
#include <vector>

namespace sdfkit {

/// Calls write(tmpPath) with a temporary path in the same folder as targetPath and with
/// the same extension (libraries that choose a format by extension keep working), then
/// renames it onto targetPath. On an exception from write, or when the rename fails, the
/// temporary file is removed and the error propagates (as sdfkit::Error for I/O errors).
/// Temporary files are also removed on SIGINT/SIGTERM. A process killed outright (SIGKILL,
/// a crash) cannot remove its temporary, ".<stem>.sdfkit-tmp-<pid><ext>": the next write of
/// the same target removes every such file whose process no longer exists.
///
/// Test hook: with SDFKIT_TEST_KILL_AT set to after-temp-open (empty temporary), mid-write
/// (temporary truncated to half the bytes), before-rename (temporary complete) or after-rename,
/// the process sends itself SIGKILL at that point of the first write that reaches it.
void writeFileAtomically(const std::string& targetPath, const std::function<void(const std::string& tmpPath)>& write);

/// The same for files that belong together (an .obj and its .mtl, a .gltf and its .bin): every
/// temporary is written (write gets them in the order of targetPaths) before the first rename,
/// so a failed or killed write replaces none of the targets; then they are renamed in order
/// (the file that names the others last). Only a rename failing after an earlier one succeeded
/// (the folder's permissions changed during the run) can leave a new companion next to an
/// old main file; the error then names the file that was not replaced.
void writeFilesAtomically(const std::vector<std::string>& targetPaths,
                          const std::function<void(const std::vector<std::string>& tmpPaths)>& write);

/// Writes bytes atomically.
void writeBytesAtomically(const std::string& targetPath, const std::string& bytes);

/// Checks early that the folder of targetPath exists and is writable; throws Error(Io).
void checkWritableTarget(const std::string& targetPath);

}  // namespace sdfkit
