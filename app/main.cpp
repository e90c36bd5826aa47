#include "app/cli.hpp"

int main(int argc, char** argv) {
  return mhgame::app::runCli(argc, argv);
}
