// The typed commands (commands.hpp): every kind written as its IDL sample and read back equal, with
// only its own fields; the kept sample's storage reused for the next command; a kind no command has
// is refused with its number; the control link's sender re-sends a kept command as written.
#include <gtest/gtest.h>

#include "mrtb/link/commands.hpp"
#include "mrtb/link/control_link.hpp"

using namespace mrtb::dds;

namespace {
Command through_idl(const Command& c, CommandSample& kept) {
  to_idl(c, kept);
  std::string why;
  std::optional<Command> back = from_idl(kept.c, why);
  EXPECT_TRUE(back.has_value()) << why;
  EXPECT_TRUE(why.empty());
  if (!back) return {};
  EXPECT_EQ(back->run_id, c.run_id);
  EXPECT_EQ(back->robot, c.robot);
  EXPECT_EQ(back->cseq, c.cseq);
  EXPECT_EQ(back->copies, c.copies);
  EXPECT_EQ(back->body.index(), c.body.index()) << command_name(c.body) << " came back as " << command_name(back->body);
  return *back;
}
}  // namespace

TEST(Commands, EveryKindRoundTripsThroughItsIdlSample) {
  CommandSample kept;
  Command c;
  c.run_id = 0xfeedface12345678ULL;
  c.robot = 3;
  c.cseq = 41;
  c.copies = true;

  c.body = cmd::Start{true, 123456789012345LL};
  Command b = through_idl(c, kept);
  EXPECT_EQ(kept.c.body._d, mrtb_dds_CMD_START);
  EXPECT_TRUE(std::get<cmd::Start>(b.body).details);
  EXPECT_EQ(std::get<cmd::Start>(b.body).t0_ns, 123456789012345LL);

  c.body = cmd::Wake{17, 0.1 + 0.2, {{0, 4}, {2, 9}, {1, 1}}, {{2, 10}}};
  b = through_idl(c, kept);
  EXPECT_EQ(kept.c.body._d, mrtb_dds_CMD_WAKE);
  const auto& w = std::get<cmd::Wake>(b.body);
  EXPECT_EQ(w.event, 17);
  EXPECT_EQ(w.clock, 0.1 + 0.2);
  EXPECT_EQ(w.deliver, (std::vector<cmd::Ref>{{0, 4}, {2, 9}, {1, 1}})) << "in the world's order";
  EXPECT_EQ(w.drop, (std::vector<cmd::Ref>{{2, 10}}));

  c.body = cmd::Wake{18, 2.5, {}, {}};  // the kept storage reused: nothing of the last wake remains
  b = through_idl(c, kept);
  EXPECT_TRUE(std::get<cmd::Wake>(b.body).deliver.empty());
  EXPECT_TRUE(std::get<cmd::Wake>(b.body).drop.empty());

  c.body = cmd::DrawReply{18, 0.625};
  b = through_idl(c, kept);
  EXPECT_EQ(std::get<cmd::DrawReply>(b.body).event, 18);
  EXPECT_EQ(std::get<cmd::DrawReply>(b.body).value, 0.625);

  c.body = cmd::Begin{"/runs/x/trials/trial_3"};
  b = through_idl(c, kept);
  EXPECT_EQ(std::string(kept.c.body._u.begin.trial_dir), "/runs/x/trials/trial_3");
  EXPECT_EQ(std::get<cmd::Begin>(b.body).trial_dir, "/runs/x/trials/trial_3");

  for (CommandBody e : {CommandBody{cmd::Stop{}}, CommandBody{cmd::Quit{}}, CommandBody{cmd::Fin{}}}) {
    c.body = e;
    through_idl(c, kept);
  }
  EXPECT_EQ(kept.c.body._d, mrtb_dds_CMD_FIN);
  EXPECT_STREQ(command_name(c.body), "FIN");
}

TEST(Commands, AKindNoCommandHasIsRefusedWithItsNumber) {
  mrtb_dds_Command s{};
  s.body._d = 99;
  std::string why;
  EXPECT_FALSE(from_idl(s, why).has_value());
  EXPECT_EQ(why, "unknown command kind 99");
}

// The world's end of the link keeps its last command as a CommandSample; a retry re-sends it, and
// what the agent reads from the copy is the command as written (its refs point into the kept storage).
TEST(Commands, TheLinksKeptCommandIsResentAsWritten) {
  struct Transport {
    std::vector<Command> reliable, copies;
    static Command read(const CommandSample& m) {
      std::string why;
      return from_idl(m.c, why).value();
    }
    void write(const CommandSample& m) { reliable.push_back(read(m)); }
    void write_copy(const CommandSample& m) { copies.push_back(read(m)); }
  } t;
  StreamSender<CommandSample> out;
  auto send = [&](CommandBody b) {
    Command c;
    c.run_id = 7;
    c.robot = 1;
    c.cseq = out.next_seq();
    c.body = std::move(b);
    to_idl(c, out.last());
    out.write(t, false);
  };
  send(cmd::Begin{"/w/trial_0"});
  send(cmd::Wake{1, 0.5, {{0, 1}, {2, 1}}, {{3, 1}}});
  ASSERT_TRUE(out.resend(t));
  ASSERT_EQ(t.copies.size(), 1u);
  EXPECT_EQ(t.copies[0].cseq, 2u);
  const auto* w = std::get_if<cmd::Wake>(&t.copies[0].body);
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->deliver, (std::vector<cmd::Ref>{{0, 1}, {2, 1}}));
  EXPECT_EQ(w->drop, (std::vector<cmd::Ref>{{3, 1}}));
  EXPECT_EQ(std::get<cmd::Begin>(t.reliable[0].body).trial_dir, "/w/trial_0");
}
