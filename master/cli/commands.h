// The dca-master command line: run, tests, constraints, truth. Returns the process exit code:
// 0 success, 1 failure while running, 2 bad usage or configuration (nothing written).
#pragma once

namespace dca {

int MasterMain(int argc, char** argv);

}  // namespace dca
