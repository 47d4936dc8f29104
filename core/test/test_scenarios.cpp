#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"

using namespace mrtb;

namespace {
std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
const std::vector<Cell> kStarts = edge_even_starts(19, 4);

std::string error_of(const std::string& text) {
  try {
    parse_scenarios(text, "s.csv", 19, kStarts);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(EdgeEven, StartsFor19x4AndHalfEvenRounding) {
  EXPECT_EQ(edge_even_starts(19, 4), (std::vector<Cell>{{0, 0}, {0, 6}, {0, 12}, {0, 18}}));
  EXPECT_EQ(edge_even_starts(19, 1), (std::vector<Cell>{{0, 9}}));
  // G=6, N=3: i*5/2 = 2.5 rounds half to even -> 2 (std::round would give 3).
  EXPECT_EQ(edge_even_starts(6, 3), (std::vector<Cell>{{0, 0}, {0, 2}, {0, 5}}));
}

TEST(ScenarioGenerator, ReproducesTheStudyFileByteForByte) {
  auto sc = generate_scenarios(19, 300, 10, 4, 0);
  std::ostringstream out;
  write_scenarios_csv(out, sc);
  EXPECT_EQ(out.str(), slurp(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv"));
}

TEST(ScenarioLoader, LoadsTheStudyFile) {
  auto sc =
      load_scenarios(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", 19, kStarts);
  ASSERT_EQ(sc.size(), 300u);
  EXPECT_EQ(sc[0].trial_id, 0);
  EXPECT_EQ(sc[0].targets.size(), 10u);
  EXPECT_EQ(sc[0].targets[0], (Cell{9, 10}));
  EXPECT_EQ(sc[299].trial_id, 299);
}

TEST(ScenarioLoader, SkipsCommentsAndBlankLinesAndHonoursMaxTrials) {
  std::string t = "# meta\n\ntrial_id,target1_x,target1_y,target2_x,target2_y\n  # c\n5,1,1,2,2\n6,3,3,,\n7,4,4,5,5\n";
  auto sc = parse_scenarios(t, "x.csv", 19, kStarts, 2);
  ASSERT_EQ(sc.size(), 2u);
  EXPECT_EQ(sc[0].trial_id, 5);
  EXPECT_EQ(sc[1].targets.size(), 1u);  // empty target2 ends the list
}

TEST(ScenarioLoader, TrialIdFallsBackToEpisodeThenRowIndex) {
  auto a = parse_scenarios("episode,target1_x,target1_y\n9,1,1\n", "e.csv", 19, kStarts);
  EXPECT_EQ(a[0].trial_id, 9);
  auto b = parse_scenarios("target1_x,target1_y\n1,1\n2,2\n", "r.csv", 19, kStarts);
  EXPECT_EQ(b[1].trial_id, 1);
}

TEST(ScenarioLoader, TargetOnStartCellIsAnError) {
  auto e = error_of("trial_id,target1_x,target1_y\n0,0,6\n");
  EXPECT_NE(e.find("s.csv:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("start cell"), std::string::npos) << e;
}

TEST(ScenarioLoader, OutOfBoundsIsAnError) {
  auto e = error_of("trial_id,target1_x,target1_y\n0,19,3\n");
  EXPECT_NE(e.find("s.csv:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("out of bounds"), std::string::npos) << e;
}

TEST(ScenarioLoader, DuplicateTargetIsAnError) {
  auto e = error_of("trial_id,target1_x,target1_y,target2_x,target2_y\n0,3,3,3,3\n");
  EXPECT_NE(e.find("duplicate"), std::string::npos) << e;
}

TEST(ScenarioLoader, NonIntegerFieldIsAnError) {
  auto e = error_of("trial_id,target1_x,target1_y\n0,3.5,3\n");
  EXPECT_NE(e.find("target1_x '3.5' is not an integer"), std::string::npos) << e;
  auto e2 = error_of("trial_id,target1_x,target1_y\nx,3,3\n");
  EXPECT_NE(e2.find("trial_id 'x' is not an integer"), std::string::npos) << e2;
}

TEST(ScenarioLoader, RowWithoutTargetsIsAnError) {
  auto e = error_of("trial_id,target1_x,target1_y\n0,,\n");
  EXPECT_NE(e.find("has no target"), std::string::npos) << e;
}

TEST(ScenarioLoader, MissingFileIsAnError) {
  try {
    load_scenarios("/nonexistent/file.csv", 19, kStarts);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open /nonexistent/file.csv: No such file"), std::string::npos)
        << e.what();
  }
}

TEST(ScenarioLoader, MissingHeaderColumnIsAnError) {
  auto e = error_of("trial_id,x,y\n0,1,1\n");
  EXPECT_NE(e.find("no target1_x"), std::string::npos) << e;
}

// Rows the loader refuses. Each case is a scenario file and the error it must give.
TEST(ScenarioLoader, BadRowsAreErrorsTable) {
  struct Case {
    const char* name;
    const char* text;
    const char* error;
  };
  const Case cases[] = {
      {"duplicate trial_id", "trial_id,target1_x,target1_y\n0,3,3\n1,4,4\n0,5,5\n",
       "s.csv:4: trial_id 0 is a duplicate (first on line 2)"},
      {"duplicate episode", "episode,target1_x,target1_y\n7,3,3\n7,4,4\n", "s.csv:3: episode 7 is a duplicate"},
      {"duplicate of a large id", "trial_id,target1_x,target1_y\n0,3,3\n2000000000,4,4\n1,5,5\n2000000000,6,6\n",
       "s.csv:5: trial_id 2000000000 is a duplicate (first on line 3)"},
      {"duplicate after ids grew", "trial_id,target1_x,target1_y\n900,3,3\n5000,4,4\n3000,5,5\n900,6,6\n",
       "s.csv:5: trial_id 900 is a duplicate (first on line 2)"},
      {"short row", "trial_id,target1_x,target1_y,target2_x,target2_y,target3_x,target3_y\n0,3,3,4,4,5,5\n1,3,3\n",
       "s.csv:3: row has 3 fields, header has 7 (a short row"},
      {"long row", "trial_id,target1_x,target1_y\n0,3,3,4,4\n", "s.csv:2: row has 5 fields, header has 3"},
      {"negative trial_id", "trial_id,target1_x,target1_y\n-1,3,3\n", "s.csv:2: trial_id -1 is negative"},
  };
  for (auto& c : cases)
    EXPECT_NE(error_of(c.text).find(c.error), std::string::npos) << c.name << ": " << error_of(c.text);
}

TEST(ScenarioLoader, PaddedShortTargetListsStillLoad) {
  // What write_scenarios_csv writes for rows with fewer targets: empty fields, same field count.
  auto sc =
      parse_scenarios("trial_id,target1_x,target1_y,target2_x,target2_y\n0,3,3,4,4\n1,5,5,,\n", "s.csv", 19, kStarts);
  ASSERT_EQ(sc.size(), 2u);
  EXPECT_EQ(sc[1].targets.size(), 1u);
}

TEST(ScenarioLoader, FolderIsNotAScenarioFile) {
  try {
    load_scenarios("/tmp", 19, kStarts);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open /tmp: it is a folder"), std::string::npos) << e.what();
  }
}

TEST(ScenarioText, EncodeDecodeRoundTripsAndRefusesGarbage) {
  // The in-process runner hands each scenario to its worker process as this one line.
  const Scenario s{41, {Cell{3, 7}, Cell{18, 0}, Cell{9, 9}}};
  const Scenario back = decode_scenario(encode_scenario(s));
  EXPECT_EQ(back.trial_id, 41);
  EXPECT_EQ(back.targets, s.targets);
  EXPECT_TRUE(decode_scenario("5").targets.empty());
  EXPECT_THROW(decode_scenario(""), std::invalid_argument);
  EXPECT_THROW(decode_scenario("5 3"), std::invalid_argument);
  EXPECT_THROW(decode_scenario("5 3 x"), std::invalid_argument);
}
