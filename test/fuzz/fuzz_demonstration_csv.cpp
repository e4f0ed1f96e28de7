// libFuzzer target: io::load_demonstration_csv on arbitrary bytes (an in-memory file).
// Byte 0 picks one of four schemas (with or without a time column and velocity columns); the
// rest is the file. Properties: no crash; a rejection is a tandem::Error; an accepted
// demonstration has ≥ min_samples rows, time(0) = 0 and strictly increasing finite times, and
// finite positions and velocities of the right shapes.
#include <cmath>

#include "fuzz_util.hpp"
#include "tandem/core/error.hpp"
#include "tandem/io/demonstration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  tandem::io::CsvSchema schema;
  schema.position_columns = {"x", "y"};
  switch (data[0] % 4) {
    case 0: schema.time_column = "t"; break;
    case 1: schema.sampling_period = 0.005; break;
    case 2: schema.time_column = "t"; schema.velocity_columns = {"vx", "vy"}; break;
    default: schema.sampling_period = 1e-3; schema.velocity_columns = {"vx", "vy"};
             schema.velocity_scale = 1000.0; break;
  }
  tandem::fuzz::MemFile file(data + 1, size - 1);
  tandem::io::Demonstration d;
  try {
    d = tandem::io::load_demonstration_csv(file.path(), schema);
  } catch (const tandem::Error&) {
    return 0;
  }
  const auto T = d.time.size();
  TANDEM_FUZZ_CHECK(T >= schema.min_samples);
  TANDEM_FUZZ_CHECK(d.time(0) == 0.0);
  for (Eigen::Index k = 1; k < T; ++k) TANDEM_FUZZ_CHECK(std::isfinite(d.time(k)) && d.time(k) > d.time(k - 1));
  TANDEM_FUZZ_CHECK(d.position.rows() == T && d.position.cols() == 2);
  TANDEM_FUZZ_CHECK(d.velocity.rows() == T && d.velocity.cols() == 2);
  TANDEM_FUZZ_CHECK(d.position.allFinite());
  TANDEM_FUZZ_CHECK(d.velocity.allFinite());
  return 0;
}
