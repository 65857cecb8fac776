// The therapist's report: structure of the HTML, and what headless Chromium draws from it.
#include "emotion/client/report.h"

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <regex>
#include <set>
#include <string>

#include "emotion/feedback_json.h"
#include "emotion/take_file.h"
#include "png_reader.h"
#include "temp_dir.h"

using namespace emotion;
using emotion::testing::TempDir;

namespace {

// The expert with the left arm held 25 degrees low through the raised-arms part, and slower.
Take FaultyPlayer(const Take& expert) {
  Take p = expert;
  p.info.player = "pat";
  const auto at = *MilestoneFrames(expert);
  for (std::size_t i = at[0]; i <= at[1]; ++i) {
    Quat& q = p.frames[i].pose[Index(Segment::kUpperArmL)];
    q = RotXDeg(-25) * q;
  }
  for (std::size_t i = 0; i < p.frames.size(); ++i) p.frames[i].time_s *= 1.2;
  return p;
}

client::ReportInput Input(const Routine& routine) {
  client::ReportInput in;
  in.patient = "Pat <Example>";
  in.date = "2026-12-13T10:00:00Z";
  in.routine = routine;
  in.expert = MakeExpertTake(routine);
  in.player = FaultyPlayer(in.expert);
  auto fb = ComputeFeedback(in.expert, in.player);
  REQUIRE(fb.ok());
  in.feedback = *fb;
  in.progress = {{"2026-12-01", 40, 35, 60, 50},
                 {"2026-12-07", 55, 50, 70, 60},
                 {"2026-12-13", fb->overall.score, fb->overall.pose_score, 0, 0}};
  return in;
}

// The scores table's row of segment k: from its first cell to the end of the row.
std::string SegmentRow(const std::string& html, std::uint32_t k) {
  const std::string table = html.substr(html.find("id=\"scores-table\""));
  const auto start = table.find("<tr><td class=\"l\">" + std::to_string(k) + ". ");
  if (start == std::string::npos) return "";
  return table.substr(start, table.find("</tr>", start) - start);
}

std::size_t Count(const std::string& hay, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("The report is one self-contained page with every section") {
  const Routine routine = *BuiltinRoutine("sun-salutation");
  const std::string html = client::RenderReportHtml(Input(routine));
  CHECK(html.rfind("<!DOCTYPE html>", 0) == 0);
  CHECK_THAT(html, Catch::Contains("Pat &lt;Example&gt;"));  // escaped, not markup
  CHECK_THAT(html, Catch::Contains("Sun salutation (Surya Namaskar)"));
  for (const char* id :
       {"scores-chart", "scores-table", "curves", "smoothness-chart", "progress-chart"}) {
    CHECK_THAT(html, Catch::Contains(std::string("id=\"") + id + "\""));
  }
  CHECK(Count(html, "<rect class=\"bar\"") >= 12 * 4);   // four bars per milestone, smoothness more
  CHECK(Count(html, "<polyline class=\"curve\"") >= 6);  // three parts, player and expert each
  // The fault is in part 2 (raised arms), on the left arm (upper arm and forearm are turned
  // alike in the world), and the report draws that arm's curve for it.
  CHECK_THAT(html, Catch::Contains("2. Raised arms pose (Hasta Uttanasana)</b>: left upper arm") ||
                       Catch::Contains("2. Raised arms pose (Hasta Uttanasana)</b>: left forearm"));
  // Nothing is fetched from elsewhere.
  CHECK_FALSE(std::regex_search(html, std::regex(R"((src|href)\s*=)")));
  CHECK(Count(html, "http") == Count(html, "http://www.w3.org/2000/svg"));
}

TEST_CASE("Headless Chromium renders the report with its charts") {
  TempDir dir;
  const Routine routine = *BuiltinRoutine("sun-salutation");
  const std::string page = dir.file("report.html"), shot = dir.file("report.png");
  std::ofstream(page) << client::RenderReportHtml(Input(routine));
  const std::string cmd =
      "chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--hide-scrollbars --user-data-dir=" +
      dir.file("profile") + " --window-size=900,2600 --screenshot=" + shot + " file://" + page +
      " >" + dir.file("chromium.log") + " 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::string error;
  const auto img = emotion::testing::ReadPng(shot, &error);
  INFO(error);
  REQUIRE(img.width == 900);
  std::size_t expert_blue = 0, player_red = 0, dark = 0;
  std::set<std::uint32_t> colours;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = img.At(x, y);
      colours.insert((p[0] << 16) | (p[1] << 8) | p[2]);
      auto near = [&](int r, int g, int b) {
        return std::abs(p[0] - r) < 12 && std::abs(p[1] - g) < 12 && std::abs(p[2] - b) < 12;
      };
      expert_blue += near(0x3b, 0x7d, 0xd8);
      player_red += near(0xd9, 0x53, 0x4f);
      dark += p[0] < 80 && p[1] < 80 && p[2] < 80;
    }
  }
  CHECK(colours.size() > 50);  // not blank
  CHECK(dark > 2000);          // text
  CHECK(expert_blue > 5000);   // bars and expert curves
  CHECK(player_red > 300);     // player curves
}

TEST_CASE("A skipped pose and what was off are in that pose's row, in words") {
  Routine routine = *BuiltinRoutine("sun-salutation");
  client::ReportInput in = Input(routine);
  // As the server stores it: the player did not hold raised arms, the coach went on, and the left
  // arm was 12 degrees low as they got there.
  in.feedback.segments[1].skipped = true;
  in.feedback.segments[1].gate_tolerance_deg = 25;
  in.feedback.segments[1].deviations = {{Segment::kUpperArmL, 0, -12.2}};
  in.feedback.segments[2].skipped = false;
  in.feedback.segments[2].deviations.clear();
  auto stored = FeedbackFromJson(FeedbackToJson(in.feedback));
  REQUIRE(stored.ok());
  in.feedback = *stored;

  std::string html = client::RenderReportHtml(in);
  const std::string row = SegmentRow(html, 2);
  INFO(row);
  CHECK_THAT(row, Catch::Contains("2. Raised arms pose (Hasta Uttanasana)"));
  CHECK_THAT(row, Catch::Contains("skipped"));
  CHECK_THAT(row, Catch::Contains("left arm 12 degrees low"));
  const std::string next = SegmentRow(html, 3);
  INFO(next);
  CHECK_THAT(next, Catch::Contains("3. Standing forward bend (Padahastasana)"));
  CHECK_THAT(next, !Catch::Contains("skipped"));
  CHECK_THAT(next, Catch::EndsWith("<td class=\"l\">none</td>"));  // nothing was off

  // A routine's titles are the therapist's text: escaped like every other.
  in.routine->milestones[1].title = "Raised <arms> & \"more\"";
  html = client::RenderReportHtml(in);
  const std::string escaped = SegmentRow(html, 2);
  INFO(escaped);
  CHECK_THAT(escaped, Catch::Contains("2. Raised &lt;arms&gt; &amp; &quot;more&quot;"));
  CHECK_THAT(escaped, Catch::Contains("skipped"));
  CHECK_THAT(escaped, Catch::Contains("left arm 12 degrees low"));
  CHECK_THAT(html, !Catch::Contains("<arms>"));
}

TEST_CASE("The report's templates parse and include only templates there are") {
  CHECK(client::CheckReportTemplates() == "");
}

TEST_CASE("A figure the coach could not give is a dash, and a wider gate is said in its row") {
  Routine routine = *BuiltinRoutine("sun-salutation");
  client::ReportInput in = Input(routine);
  in.feedback.segments[3].timing.tempo_ratio = std::numeric_limits<double>::quiet_NaN();
  in.feedback.segments[4].gate_tolerance_deg = routine.milestones[4].gate.tolerance_deg + 10;
  const std::string html = client::RenderReportHtml(in);
  const std::string row = SegmentRow(html, 4);
  INFO(row);
  CHECK_THAT(row, Catch::Contains("<td>\u2013&times;</td>"));
  CHECK_THAT(row, !Catch::Contains("nan"));
  const std::string wider = SegmentRow(html, 5);
  INFO(wider);
  char within[64];
  std::snprintf(within, sizeof within, "held within %.0f&deg;",
                routine.milestones[4].gate.tolerance_deg + 10);
  CHECK_THAT(wider, Catch::Contains(within));
  CHECK_THAT(SegmentRow(html, 6), !Catch::Contains("held within"));
}
