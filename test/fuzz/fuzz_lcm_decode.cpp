// libFuzzer target: io::decode_into() for every tandem LCM type.
// Input: byte 0 picks the type (mod 5), the rest is the LCM payload.
// Properties: no crash and no exception; a payload decoded ok re-encodes to exactly its own
// size (shorter only when a string holds a NUL), and that encoding decodes ok again to the
// same bytes (decode ∘ encode is a fixed point).
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/robot_joint_state_t.hpp>
#include <tandem/task_belief_t.hpp>

#include <cstring>
#include <vector>

#include "fuzz_util.hpp"
#include "tandem/io/message_decode.hpp"

namespace {

template <class Msg>
void check(const std::uint8_t* data, std::size_t size) {
  using tandem::io::DecodeStatus;
  Msg m;
  const DecodeStatus s = tandem::io::decode_into(data, size, m);
  if (size >= 8 && tandem::io::payload_fingerprint(data) != Msg::getHash())
    TANDEM_FUZZ_CHECK(s != DecodeStatus::ok);
  if (s != DecodeStatus::ok) return;
  const int n = m.getEncodedSize();
  TANDEM_FUZZ_CHECK(n == static_cast<int>(size));
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(n));
  // lcm-gen encodes a string up to its first NUL (strlen) but decodes all its bytes, so a
  // string with an embedded NUL re-encodes shorter (docs/reliability.md); only then may the
  // encoding be shorter than the payload.
  const int written = m.encode(buf.data(), 0, n);
  TANDEM_FUZZ_CHECK(written > 0 && written <= n);
  if (written < n) TANDEM_FUZZ_CHECK(std::memchr(data, 0, size) != nullptr);
  buf.resize(static_cast<std::size_t>(written));
  Msg again;
  TANDEM_FUZZ_CHECK(tandem::io::decode_into(buf.data(), buf.size(), again) == DecodeStatus::ok);
  std::vector<std::uint8_t> buf2(buf.size());
  TANDEM_FUZZ_CHECK(again.encode(buf2.data(), 0, written) == written);
  TANDEM_FUZZ_CHECK(buf == buf2);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t* p = data + 1;
  const std::size_t n = size - 1;
  switch (data[0] % 5) {
    case 0: check<tandem::human_pose_t>(p, n); break;
    case 1: check<tandem::robot_joint_state_t>(p, n); break;
    case 2: check<tandem::joint_target_t>(p, n); break;
    case 3: check<tandem::task_belief_t>(p, n); break;
    default: check<tandem::daemon_status_t>(p, n); break;
  }
  return 0;
}
