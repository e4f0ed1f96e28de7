// decode_into(): round trip, and every kind of bad payload classified without an exception.
#include <gtest/gtest.h>

#include <cstring>
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/task_belief_t.hpp>
#include <vector>

#include "tandem/io/message_decode.hpp"

namespace tt = tandem::io;

namespace {

template <class Msg>
std::vector<std::uint8_t> encode(const Msg& m) {
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

tandem::human_pose_t pose() {
  tandem::human_pose_t m{};
  m.utime = 1234567;
  m.seq = 42;
  m.source_id = -3;
  for (int i = 0; i < 3; ++i) m.position[i] = 0.1 * (i + 1);
  m.orientation[0] = 1;
  for (int i = 0; i < 9; ++i) m.position_cov[i / 3][i % 3] = i == 0 || i == 4 || i == 8 ? 1e-4 : 0;
  return m;
}

}  // namespace

TEST(MessageDecode, RoundTripOfAPose) {
  const auto m = pose();
  const auto buf = encode(m);
  EXPECT_EQ(buf.size(), 8u + 8 + 8 + 4 + 8 * (3 + 4 + 9));
  tandem::human_pose_t out{};
  ASSERT_EQ(tt::decode_into(buf.data(), buf.size(), out), tt::DecodeStatus::ok);
  EXPECT_EQ(out.utime, m.utime);
  EXPECT_EQ(out.seq, m.seq);
  EXPECT_EQ(out.source_id, m.source_id);
  EXPECT_EQ(std::memcmp(out.position, m.position, sizeof m.position), 0);
  EXPECT_EQ(std::memcmp(out.position_cov, m.position_cov, sizeof m.position_cov), 0);
  EXPECT_EQ(tt::payload_fingerprint(buf.data()), tandem::human_pose_t::getHash());
}

TEST(MessageDecode, TruncatedOrPaddedPayloadsAreUndecodable) {
  const auto buf = encode(pose());
  tandem::human_pose_t out{};
  for (std::size_t n : {std::size_t{0}, std::size_t{7}, std::size_t{8}, std::size_t{20}, buf.size() - 1})
    EXPECT_EQ(tt::decode_into(buf.data(), n, out), tt::DecodeStatus::undecodable) << n;
  auto padded = buf;
  padded.push_back(0);
  EXPECT_EQ(tt::decode_into(padded.data(), padded.size(), out), tt::DecodeStatus::undecodable);
  EXPECT_EQ(tt::decode_into(nullptr, 100, out), tt::DecodeStatus::undecodable);
  EXPECT_STREQ(tt::to_string(tt::DecodeStatus::undecodable), "undecodable");
}

TEST(MessageDecode, OtherTypesAndCorruptFingerprintsAreRecognised) {
  tandem::joint_target_t jt{};
  jt.seq = 5;
  const auto other = encode(jt);
  tandem::human_pose_t out{};
  EXPECT_EQ(tt::decode_into(other.data(), other.size(), out), tt::DecodeStatus::wrong_fingerprint);
  auto buf = encode(pose());
  buf[3] ^= 0x10;
  EXPECT_EQ(tt::decode_into(buf.data(), buf.size(), out), tt::DecodeStatus::wrong_fingerprint);
  // A pose as a joint target: the fingerprint check comes first, whatever the length.
  const auto p = encode(pose());
  tandem::joint_target_t jout{};
  EXPECT_EQ(tt::decode_into(p.data(), p.size(), jout), tt::DecodeStatus::wrong_fingerprint);
  EXPECT_STREQ(tt::to_string(tt::DecodeStatus::wrong_fingerprint), "wrong_fingerprint");
}

TEST(MessageDecode, ForgedCountsInVariableLengthTypesDoNotEscapeAsExceptions) {
  tandem::task_belief_t b;
  b.utime = 1;
  b.seq = 2;
  b.num_tasks = 2;
  b.task_names = {"handover", "pour"};
  b.probability = {0.9, 0.2};
  b.normalised = {0.8, 0.2};
  b.decision = 0;
  b.decision_name = "handover";
  b.observed_fraction = 0.5;
  auto buf = encode(b);
  tandem::task_belief_t out;
  ASSERT_EQ(tt::decode_into(buf.data(), buf.size(), out), tt::DecodeStatus::ok);
  EXPECT_EQ(out.task_names[1], "pour");
  EXPECT_EQ(out.decision_name, "handover");
  // num_tasks sits after the hash, utime and seq (bytes 24..27, big-endian).
  auto neg = buf;
  neg[24] = 0xff;
  neg[25] = 0xff;
  neg[26] = 0xff;
  neg[27] = 0xfe;  // −2: lcm-gen's resize() throws std::length_error
  EXPECT_EQ(tt::decode_into(neg.data(), neg.size(), out), tt::DecodeStatus::undecodable);
  // A string length of 0 (lcm-gen assigns length − 1 characters): std::length_error too.
  auto zero_len = buf;
  zero_len[28] = zero_len[29] = zero_len[30] = zero_len[31] = 0;
  EXPECT_EQ(tt::decode_into(zero_len.data(), zero_len.size(), out), tt::DecodeStatus::undecodable);
  // More tasks than the payload can hold: decode runs out of bytes.
  auto many = buf;
  many[27] = 50;
  EXPECT_EQ(tt::decode_into(many.data(), many.size(), out), tt::DecodeStatus::undecodable);

  // A count of 2·10⁸ in a payload of a few bytes: refused before lcm-gen allocates (without
  // the bound, decode reserved ~6 GB of strings first; test/fuzz/lcm_decode found it).
  auto huge = buf;
  huge[24] = 0x0d;
  huge[25] = huge[26] = huge[27] = 0;
  EXPECT_EQ(tt::decode_into(huge.data(), huge.size(), out), tt::DecodeStatus::undecodable);
  // The bound is tight: the smallest payload with n tasks (empty names) still decodes.
  tandem::task_belief_t small;
  small.num_tasks = 3;
  small.task_names = {"", "", ""};
  small.probability = small.normalised = {0.0, 0.0, 0.0};
  small.decision = -1;
  const auto sm = encode(small);
  EXPECT_EQ(sm.size(), 28u + 21u * 3u + 17u);
  EXPECT_EQ(tt::decode_into(sm.data(), sm.size(), out), tt::DecodeStatus::ok);
  EXPECT_EQ(tt::decode_into(sm.data(), sm.size() - 1, out), tt::DecodeStatus::undecodable);

  tandem::daemon_status_t s{};
  s.state_name = "tracking";
  s.message = "";
  const auto sb = encode(s);
  tandem::daemon_status_t sout;
  EXPECT_EQ(tt::decode_into(sb.data(), sb.size(), sout), tt::DecodeStatus::ok);
  EXPECT_EQ(sout.state_name, "tracking");
  // A string length of INT32_MIN (lcm-gen would compute length − 1 with signed overflow and
  // read 2 GB past the buffer; test/fuzz/lcm_decode found it), of 0 and past the end: refused.
  for (const std::uint32_t len : {0x80000000u, 0u, 0xffffffffu, 1000u}) {
    auto bad = sb;  // state_name's length sits at bytes 25..28 (after hash, utime, seq, state)
    for (int i = 0; i < 4; ++i) bad[static_cast<std::size_t>(25 + i)] = static_cast<std::uint8_t>(len >> (24 - 8 * i));
    EXPECT_EQ(tt::decode_into(bad.data(), bad.size(), sout), tt::DecodeStatus::undecodable) << len;
  }
  auto bad_name = buf;  // task_belief_t: the first task name's length (bytes 28..31)
  bad_name[28] = 0x80;
  bad_name[29] = bad_name[30] = bad_name[31] = 0;
  EXPECT_EQ(tt::decode_into(bad_name.data(), bad_name.size(), out), tt::DecodeStatus::undecodable);
}
