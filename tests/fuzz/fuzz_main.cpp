// A libFuzzer target; SDFKIT_FUZZ_TARGET names the harness (tests/fuzz/harness.h).
#include <cstddef>
#include <cstdint>

#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sdfkit::fuzz::runTarget(SDFKIT_FUZZ_TARGET, data, size);
}
