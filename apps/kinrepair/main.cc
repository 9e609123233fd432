// kinrepair command-line tool: thin subcommands over the library.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "kinrepair/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"kinrepair: repair optical motion-capture marker data"};
  app.require_subcommand(1);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const kinrepair::Error& e) {
    std::fprintf(stderr, "kinrepair: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
