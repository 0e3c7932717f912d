#pragma once
// The command line's progress bar (core/progress.h sink) and -q.
namespace sdfkit::app {

/// Installs the terminal progress bar when stderr is a terminal and not quiet; with quiet,
/// warnings are not printed either (warningsEnabled()).
void setUpProgress(bool quiet);
bool warningsEnabled();

}  // namespace sdfkit::app
