#include "master/cli/commands.h"

int main(int argc, char** argv) {
  return dca::MasterMain(argc, argv);
}
