#include "mrtb/link/commands.hpp"

#include "mrtb/core/overloaded.hpp"

namespace mrtb::dds {

namespace {

void refs_to_idl(const std::vector<cmd::Ref>& in, std::vector<mrtb_dds_Ref>& out, dds_sequence_mrtb_dds_Ref& seq) {
  out.clear();
  out.reserve(in.size());
  for (auto& [s, q] : in) out.push_back(mrtb_dds_Ref{s, q});
  seq._buffer = out.data();
  seq._length = seq._maximum = uint32_t(out.size());
  seq._release = false;
}

std::vector<cmd::Ref> refs_from_idl(const dds_sequence_mrtb_dds_Ref& seq) {
  std::vector<cmd::Ref> v;
  v.reserve(seq._length);
  for (uint32_t k = 0; k < seq._length; ++k) v.emplace_back(seq._buffer[k].sender, seq._buffer[k].seq);
  return v;
}
}  // namespace

const char* command_name(const CommandBody& b) {
  static constexpr const char* k[] = {"START", "WAKE", "DRAW_REPLY", "STOP", "QUIT", "BEGIN", "FIN"};
  return k[b.index()];
}

void to_idl(const Command& c, CommandSample& out) {
  mrtb_dds_Command& s = out.c;
  s = mrtb_dds_Command{};
  s.run_id = c.run_id;
  s.robot = c.robot;
  s.cseq = c.cseq;
  s.copies = c.copies;
  auto& u = s.body;
  std::visit(Overloaded{[&](const cmd::Start& x) {
                          u._d = mrtb_dds_CMD_START;
                          u._u.start.details = x.details;
                          u._u.start.t0_ns = x.t0_ns;
                        },
                        [&](const cmd::Wake& x) {
                          u._d = mrtb_dds_CMD_WAKE;
                          u._u.wake.event = x.event;
                          u._u.wake.clock = x.clock;
                          refs_to_idl(x.deliver, out.deliver, u._u.wake.deliver);
                          refs_to_idl(x.drop, out.drop, u._u.wake.drop);
                        },
                        [&](const cmd::DrawReply& x) {
                          u._d = mrtb_dds_CMD_DRAW_REPLY;
                          u._u.draw_reply.event = x.event;
                          u._u.draw_reply.value = x.value;
                        },
                        [&](const cmd::Stop&) { u._d = mrtb_dds_CMD_STOP; },
                        [&](const cmd::Quit&) { u._d = mrtb_dds_CMD_QUIT; },
                        [&](const cmd::Begin& x) {
                          u._d = mrtb_dds_CMD_BEGIN;
                          out.text = x.trial_dir;
                          u._u.begin.trial_dir = out.text.data();
                        },
                        [&](const cmd::Fin&) { u._d = mrtb_dds_CMD_FIN; }},
             c.body);
}

std::optional<Command> from_idl(const mrtb_dds_Command& s, std::string& why) {
  Command c;
  c.run_id = s.run_id;
  c.robot = s.robot;
  c.cseq = s.cseq;
  c.copies = s.copies;
  const auto& u = s.body._u;
  switch (s.body._d) {
    case mrtb_dds_CMD_START: c.body = cmd::Start{u.start.details, u.start.t0_ns}; break;
    case mrtb_dds_CMD_WAKE:
      c.body = cmd::Wake{u.wake.event, u.wake.clock, refs_from_idl(u.wake.deliver), refs_from_idl(u.wake.drop)};
      break;
    case mrtb_dds_CMD_DRAW_REPLY: c.body = cmd::DrawReply{u.draw_reply.event, u.draw_reply.value}; break;
    case mrtb_dds_CMD_STOP: c.body = cmd::Stop{}; break;
    case mrtb_dds_CMD_QUIT: c.body = cmd::Quit{}; break;
    case mrtb_dds_CMD_BEGIN: c.body = cmd::Begin{u.begin.trial_dir ? u.begin.trial_dir : ""}; break;
    case mrtb_dds_CMD_FIN: c.body = cmd::Fin{}; break;
    default: why = "unknown command kind " + std::to_string(int(s.body._d)); return std::nullopt;
  }
  return c;
}

}  // namespace mrtb::dds
