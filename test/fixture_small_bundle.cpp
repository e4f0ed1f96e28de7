// The fixture test `fixture.small_bundle`: trains the tests' small model once per ctest run and
// saves it where the test processes load it (model/model_fixture.hpp, small_bundle()).
#include <cstdio>
#include <exception>

#include "model/model_fixture.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <model file to write>\n", argv[0]);
    return 2;
  }
  try {
    tandem::model::save_bundle(tandem::test::train_small_bundle(), argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fixture.small_bundle: %s\n", e.what());
    return 1;
  }
  return 0;
}
