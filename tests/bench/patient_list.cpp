// The patients' list of a large clinic (docs/benchmarks.md, "The patients' list"): the real
// session server in this process (port 0, SQLite in a temporary folder) with one therapist looking
// after N patients, each with a prescription and S sessions. Times, alternating in one run:
//   one at a time: ListAccounts, then ListSessions and GetProgramme for each patient (the calls
//                  the portal's list made before ListPatientOverviews);
//   overviews:     ListAccounts, then ListPatientOverviews for 200 patients a call;
//   page:          the portal's GET /patients, which makes the overviews' calls.
//
//   patient_list [--patients N] [--sessions S] [--rounds R]
// (defaults 200 patients, 10 sessions each, 15 rounds; at most 200 sessions, the server's quota
// of a patient's sessions a day)
#define CATCH_CONFIG_RUNNER  // the fixtures' helpers include Catch; nothing here runs a test
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_clinic.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"

namespace {

namespace v1 = emotion::v1;
using emotion::testing::Ctx;
using emotion::testing::HttpReply;
using emotion::testing::WebClient;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage = "usage: patient_list [--patients N] [--sessions S] [--rounds R]\n";
constexpr int kBatch = 200;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

using emotion::testing::Check;

struct Clinic {
  emotion::testing::BenchClinic clinic{"patient_list"};
  std::unique_ptr<v1::Accounts::Stub> accounts = v1::Accounts::NewStub(clinic.channel());
  std::unique_ptr<v1::History::Stub> history = v1::History::NewStub(clinic.channel());
  std::unique_ptr<v1::Programmes::Stub> programmes = v1::Programmes::NewStub(clinic.channel());
  std::string therapist_token;

  Clinic(int patients, int sessions) {
    auto sessions_stub = v1::Sessions::NewStub(clinic.channel());
    const std::int64_t therapist = clinic.Register("ther", v1::ROLE_THERAPIST);
    therapist_token = clinic.Login("ther");
    for (int i = 0; i < patients; ++i) {
      const std::string name = "pat" + std::to_string(i);
      const std::int64_t id = clinic.Register(name, v1::ROLE_PLAYER);
      clinic.Assign(therapist, id);
      v1::PrescribeRequest prescribe;
      prescribe.set_patient_id(id);
      v1::Prescription* p = prescribe.mutable_prescription();
      v1::PrescribedRoutine* r = p->add_routines();
      r->set_routine_id("sun-salutation");
      r->set_tolerance_deg(20);
      r->set_hold_s(1);
      p->set_times_per_week(3);
      p->set_from("2026-01-05");
      p->set_until("2027-12-26");
      p->set_time_zone("Europe/Amsterdam");
      v1::PrescriptionVersion version;
      Check(programmes->Prescribe(Ctx(therapist_token).get(), prescribe, &version), "prescribe");
      const std::string token = clinic.Login(name);
      for (int s = 0; s < sessions; ++s) {  // each begun and ended at once: a session missed
        v1::EndSessionRequest end;
        end.set_session_id(clinic.Start(token).id());
        v1::Session ended;
        Check(sessions_stub->EndSession(Ctx(token).get(), end, &ended), "end");
      }
    }
    clinic.StartPortal();
  }

  std::vector<std::int64_t> Patients() const {
    v1::ListAccountsRequest req;
    req.set_role(v1::ROLE_PLAYER);
    v1::ListAccountsResponse list;
    Check(accounts->ListAccounts(Ctx(therapist_token).get(), req, &list), "list accounts");
    std::vector<std::int64_t> ids;
    for (const v1::Account& a : list.accounts()) ids.push_back(a.id());
    return ids;
  }
  // The list's figures one patient at a time; returns the sessions seen, as a check.
  std::size_t OneAtATime() const {
    std::size_t seen = 0;
    for (std::int64_t id : Patients()) {
      v1::ListSessionsRequest sreq;
      sreq.set_patient_id(id);
      v1::ListSessionsResponse sessions;
      Check(history->ListSessions(Ctx(therapist_token).get(), sreq, &sessions), "list sessions");
      seen += static_cast<std::size_t>(sessions.sessions_size());
      v1::GetProgrammeRequest preq;
      preq.set_patient_id(id);
      v1::Programme programme;
      Check(programmes->GetProgramme(Ctx(therapist_token).get(), preq, &programme), "programme");
    }
    return seen;
  }
  std::size_t Overviews() const {
    const std::vector<std::int64_t> ids = Patients();
    std::size_t seen = 0;
    for (std::size_t at = 0; at < ids.size(); at += kBatch) {
      v1::ListPatientOverviewsRequest req;
      for (std::size_t i = at; i < std::min(ids.size(), at + kBatch); ++i)
        req.add_patient_ids(ids[i]);
      v1::ListPatientOverviewsResponse resp;
      Check(programmes->ListPatientOverviews(Ctx(therapist_token).get(), req, &resp), "overviews");
      for (const v1::PatientOverview& o : resp.patients()) seen += o.sessions();
    }
    return seen;
  }
};

}  // namespace

int main(int argc, char** argv) {
  int patients = 200, sessions = 10, rounds = 15;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) {
      std::fputs(kUsage, stderr);
      return 2;
    }
    const int value = std::atoi(argv[++i]);
    if (flag == "--patients" && value >= 1 && value <= 5000) {
      patients = value;
    } else if (flag == "--sessions" && value >= 0 && value <= 200) {
      sessions = value;
    } else if (flag == "--rounds" && value >= 1 && value <= 1000) {
      rounds = value;
    } else {
      std::fputs(kUsage, stderr);
      return 2;
    }
  }
  try {
    const auto setup = Clock::now();
    Clinic c(patients, sessions);
    std::printf("%d patients, %d sessions each, set up in %.1f s\n", patients, sessions,
                Ms(Clock::now() - setup) / 1000);
    WebClient browser = c.clinic.SignIn("ther");
    const std::size_t expected = static_cast<std::size_t>(patients) * sessions;
    std::vector<double> one, batched, page;
    for (int r = 0; r < rounds; ++r) {
      auto t0 = Clock::now();
      if (c.OneAtATime() != expected) throw std::runtime_error("one at a time: sessions missing");
      one.push_back(Ms(Clock::now() - t0));
      t0 = Clock::now();
      if (c.Overviews() != expected) throw std::runtime_error("overviews: sessions missing");
      batched.push_back(Ms(Clock::now() - t0));
      t0 = Clock::now();
      const HttpReply list = browser.Get("/patients");
      // Every row with its figures: a failed overview call would still give a page.
      if (list.status != 200 || list.body.find("no programme") != std::string::npos)
        throw std::runtime_error("/patients: " + std::to_string(list.status) +
                                 " or a row without figures");
      page.push_back(Ms(Clock::now() - t0));
    }
    std::printf("%-16s %10s %10s\n", "the list's calls", "median ms", "p90 ms");
    const auto row = [](const char* name, const std::vector<double>& v) {
      std::printf("%-16s %10.1f %10.1f\n", name, Percentile(v, 0.5), Percentile(v, 0.9));
    };
    row("one at a time", one);
    row("overviews", batched);
    row("GET /patients", page);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "patient_list: %s\n", e.what());
    return 1;
  }
  return 0;
}
