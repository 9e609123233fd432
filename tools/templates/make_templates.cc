// kinrepair-make-templates DIR: writes DIR/<name>.json for every template derived from DIR/cmu41.json
// (templates/derived.h), so that the shipped templates come from the code, never from hand edits.
// Run from the repository root as `./build/kinrepair-make-templates templates` (templates/README.md).
#include <cstdio>
#include <filesystem>
#include <string>

#include "kinrepair/core/error.h"
#include "kinrepair/subject/subject.h"
#include "kinrepair/templates/derived.h"

int main(int argc, char** argv) {
  if (argc != 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fprintf(stderr, "usage: kinrepair-make-templates DIR   (reads DIR/cmu41.json, writes DIR/<name>.json for %s)\n",
                 "cluster-lower, pig-full, pig-lower");
    return 2;
  }
  try {
    const std::filesystem::path dir(argv[1]);
    const kinrepair::Subject cmu41 = kinrepair::read_subject(dir / "cmu41.json");
    for (const auto& name : kinrepair::derived_template_names()) {
      const kinrepair::Subject s = kinrepair::derive_template(name, cmu41);
      const auto path = dir / (name + ".json");
      kinrepair::write_subject(path, s);
      std::printf("wrote %s (%d markers, %d joints)\n", path.c_str(), s.layout.num_markers(), s.skeleton.num_joints());
    }
  } catch (const kinrepair::Error& e) {
    std::fprintf(stderr, "kinrepair-make-templates: %s\n", e.what());
    return 1;
  }
  return 0;
}
