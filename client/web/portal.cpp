#include "portal.h"

#include <sodium.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <optional>
#include <vector>

#include "assets.h"
#include "emotion/authoring.h"
#include "emotion/client/connection.h"
#include "emotion/client/replica.h"
#include "emotion/client/report_source.h"
#include "emotion/client/token_keys.h"
#include "emotion/feedback_json.h"
#include "emotion/mutex.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/names.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "live_feed.h"
#include "multipart.h"
#include "programme_section.h"
#include "routine_editor.h"
#include "templates.h"

namespace emotion::web {
namespace {

constexpr std::chrono::seconds kCallDeadline{10};
// A whole download: an hour's take as CSV over a slow clinic link.
constexpr std::chrono::seconds kExportDeadline{900};
constexpr std::size_t kMaxNameBytes = 64;
constexpr std::size_t kMaxPasswordBytes = 256;
constexpr std::size_t kMaxSearchBytes = 64;
constexpr std::size_t kDownloadChunk = 64 << 10;
constexpr std::int64_t kWeekS = 7 * 24 * 3600;
// Patients a ListPatientOverviews call asks for (the most the server takes).
constexpr std::size_t kOverviewBatch = 200;

// Nothing inline may run: scripts and styles come from /static only.
constexpr const char* kCsp =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; form-action 'self'; frame-ancestors 'none'; base-uri 'none'";

std::int64_t NowUnix() {
  return std::chrono::duration_cast<std::chrono::seconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::unique_ptr<grpc::ClientContext> Call(const std::string& token,
                                          std::chrono::seconds deadline = kCallDeadline) {
  return v1::CallContext(token, deadline);
}

std::string RandomHex(std::size_t bytes) {
  std::vector<unsigned char> b(bytes);
  randombytes_buf(b.data(), b.size());
  std::string out(2 * bytes + 1, '\0');
  sodium_bin2hex(out.data(), out.size(), b.data(), b.size());
  out.pop_back();
  return out;
}

// A session token as the server hands them out (base64url), or nothing.
bool PlausibleToken(const std::string& t) {
  return !t.empty() && t.size() <= 128 && std::all_of(t.begin(), t.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_';
  });
}

bool ParseId(const std::string& text, std::int64_t& out) {
  if (text.empty() || text.size() > 18) return false;
  if (!std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return false;
  out = std::stoll(text);
  return out > 0;
}

std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t at = 1;
  while (at <= path.size()) {
    const auto slash = path.find('/', at);
    const std::string part =
        path.substr(at, slash == std::string::npos ? std::string::npos : slash - at);
    if (!part.empty()) parts.push_back(part);
    if (slash == std::string::npos) break;
    at = slash + 1;
  }
  return parts;
}

// Every page Route answers, as PageOfPath names it.
constexpr const char* kPages[] = {
    "/",
    "/healthz",
    "/login",
    "/logout",
    "/password",
    "/patients",
    "/patients/{id}",
    "/patients/{id}/routines",
    "/patients/{id}/programme",
    "/sessions/{id}",
    "/sessions/{id}/download",
    "/sessions/{id}/routine",
    "/sessions/{id}/routine/timeline",
    "/routines",
    "/live/{id}",
    "/live/{id}/events",
    "/live/{id}/calibrate",
    "/admin",
    "/admin/accounts",
    "/admin/assign",
    "/admin/routines",
};

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string NameOf(const v1::Account& a) {
  return a.display_name().empty() ? a.name() : a.display_name();
}

std::string Score(double v) {
  if (!std::isfinite(v)) return "\u2013";  // an en dash
  char buf[16];
  std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

// A signed-in user, as the server knows them.
struct User {
  std::string token;
  v1::Account account;
  std::string csrf;
  bool staff() const {
    return account.role() == v1::ROLE_THERAPIST || account.role() == v1::ROLE_ADMIN;
  }
  bool admin() const { return account.role() == v1::ROLE_ADMIN; }
};

// The body the live view and the routine editor draw: of 1.75 m, as the rendering client's default.
BodyDimensions DrawnBody() { return BodyDimensions::ForHeight(1.75); }

// The signed-in user as the page's header shows them.
View UserView(const User& u) {
  return ViewObject{{"id", std::to_string(u.account.id())},
                    {"name", NameOf(u.account)},
                    {"role", v1::RoleName(u.account.role())},
                    {"staff", u.staff()},
                    {"admin", u.admin()}};
}

// The page of template `name` made from `view`, in the portal's layout (templates/layout.html).
// `scripts`: the static files (assets.h) the page runs, in order. A signed-in user's pages carry
// their CSRF token, which the forms' {{>csrf}} puts in.
Response Page(int status, const std::string& title, std::string_view name, View view,
              const User* user, const std::vector<std::string>& scripts = {}) {
  View layout;
  layout.set("title", title);
  ViewList script_list(scripts.begin(), scripts.end());
  layout.set("scripts", script_list);
  if (user) {
    view.set("csrf", user->csrf);
    layout.set("csrf", user->csrf);
    layout.set("user", UserView(*user));
  }
  layout.set("main", RenderTemplate(name, view));
  Response r;
  r.status = status;
  r.body = RenderTemplate("layout", layout);
  return r;
}

Response ErrorPage(int status, const std::string& message, const User* user) {
  const char* title = status == 400   ? "Bad request"
                      : status == 403 ? "Not allowed"
                      : status == 404 ? "Not found"
                      : status == 405 ? "Method not allowed"
                      : status == 409 ? "Conflict"
                      : status == 429 ? "Too many attempts"
                      : status == 503 ? "Server unavailable"
                                      : "Error";
  return Page(status, title, "error", ViewObject{{"heading", title}, {"message", message}}, user);
}

// /healthz: the portal is up and answering (docs/operations.md).
Response HealthAnswer() {
  Response r;
  r.content_type = "text/plain; charset=utf-8";
  r.body = "ok\n";
  return r;
}

Response Redirect(const std::string& to) {
  Response r;
  r.status = 303;
  r.Header("Location", to);
  r.content_type = "text/plain; charset=utf-8";
  r.body = "See " + to + "\n";
  return r;
}

}  // namespace

std::string CookieName(const char* base, bool secure) {
  return (secure ? "__Host-" : "") + std::string(base);
}

namespace {

std::string CookieAttributes(bool secure) {
  return std::string("; Path=/; HttpOnly; SameSite=Strict") + (secure ? "; Secure" : "");
}

Response SignedOut(bool secure) {
  Response r = Redirect("/login");
  r.Header("Set-Cookie",
           CookieName(kTokenCookie, secure) + "=" + CookieAttributes(secure) + "; Max-Age=0");
  return r;
}

// The one place a server's answer becomes an HTTP status and page.
Response FromStatus(const grpc::Status& s, const User* user, const std::string& server,
                    bool secure) {
  switch (s.error_code()) {
    case grpc::StatusCode::UNAUTHENTICATED:
      return SignedOut(secure);
    case grpc::StatusCode::PERMISSION_DENIED:
      return ErrorPage(403, "You may not see or change this: " + s.error_message() + ".", user);
    case grpc::StatusCode::NOT_FOUND:
      return ErrorPage(404, s.error_message(), user);
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      return ErrorPage(400, s.error_message(), user);
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::FAILED_PRECONDITION:
      return ErrorPage(409, s.error_message(), user);
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return ErrorPage(429, s.error_message(), user);
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return ErrorPage(503,
                       "The session server at " + server + " did not answer (" + s.error_message() +
                           "). Try again shortly.",
                       user);
    default:
      return ErrorPage(502, "The session server failed: " + s.error_message(), user);
  }
}

// A small line of the overall scores, oldest first, for the patients' list
// (templates/sparkline.html).
View Sparkline(const std::vector<double>& scores) {
  if (scores.size() < 2) return ViewObject{{"few", scores.empty() ? "no scores" : "one score"}};
  std::string points;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", i ? " " : "",
                  2 + 116.0 * static_cast<double>(i) / static_cast<double>(scores.size() - 1),
                  26 - 24 * std::clamp(scores[i], 0.0, 100.0) / 100.0);
    points += buf;
  }
  return ViewObject{{"points", points},
                    {"count", std::to_string(scores.size())},
                    {"latest", Score(scores.back())}};
}

// One row of a patient's sessions (templates/patient.html).
View SessionRow(const v1::Session& s, const std::string& routine_title, std::size_t milestones) {
  const bool finished = s.state() == v1::SESSION_STATE_FINISHED;
  return ViewObject{{"id", std::to_string(s.id())},
                    {"date", client::DateText(s.started_unix())},
                    {"routine", routine_title},
                    {"mode", v1::SessionModeName(s.mode())},
                    {"state", v1::SessionStateName(s.state())},
                    {"watch", s.state() == v1::SESSION_STATE_ACTIVE},
                    {"score", finished ? Score(s.score()) : "\u2013"},
                    {"milestones", std::to_string(s.milestones_completed()) +
                                       (milestones ? " of " + std::to_string(milestones) : "")}};
}

// What a session's pages say of it whatever its state: its number, and where "back" goes (an
// expert recording's "patient" is its author: it belongs with the routines, not a patient).
View SessionView(const v1::Session& session) {
  return ViewObject{{"id", std::to_string(session.id())},
                    {"expert", session.kind() == v1::SESSION_KIND_EXPERT_RECORDING},
                    {"patient_id", std::to_string(session.patient_id())}};
}

// A routine as the lists show it.
View RoutineRow(const v1::Routine& r) {
  return ViewObject{
      {"id", r.id()}, {"title", r.title()}, {"milestones", std::to_string(r.milestones_size())}};
}

}  // namespace

std::string CsrfTokenFor(const std::string& secret) {
  return client::TokenKey(secret, "emotion-web csrf v1");
}

// Counts the pages that hold a whole take (PortalOptions::max_take_pages). Enter waits for a
// turn; what it returns gives the turn back when the page is made.
class TakePages {
 public:
  explicit TakePages(int most) : most_(std::max(1, most)) {}
  // Empty after `wait` without a turn.
  std::shared_ptr<void> Enter(std::chrono::milliseconds wait) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    if (!left_.WaitFor(lock, wait,
                       [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return running_ < most_; })) {
      return nullptr;
    }
    peak_ = std::max(peak_, ++running_);
    return std::shared_ptr<void>(this, [](TakePages* pages) { pages->Leave(); });
  }
  int peak() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    return peak_;
  }

 private:
  void Leave() ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      --running_;
    }
    left_.NotifyOne();
  }
  const int most_;
  mutable Mutex mu_;
  CondVar left_;
  int running_ ABSL_GUARDED_BY(mu_) = 0;
  int peak_ ABSL_GUARDED_BY(mu_) = 0;
};

constexpr auto kTakePageWait = std::chrono::seconds(10);

struct Portal::Impl {
  explicit Impl(PortalOptions o)
      : options(std::move(o)),
        take_pages(options.max_take_pages),
        accounts(v1::Accounts::NewStub(options.channel)),
        routines(v1::Routines::NewStub(options.channel)),
        sessions(v1::Sessions::NewStub(options.channel)),
        history(v1::History::NewStub(options.channel)),
        programmes(v1::Programmes::NewStub(options.channel)) {}

  PortalOptions options;
  TakePages take_pages;
  std::unique_ptr<v1::Accounts::Stub> accounts;
  std::unique_ptr<v1::Routines::Stub> routines;
  std::unique_ptr<v1::Sessions::Stub> sessions;
  std::unique_ptr<v1::History::Stub> history;
  std::unique_ptr<v1::Programmes::Stub> programmes;

  Response Status(const grpc::Status& s, const User* u) const {
    return FromStatus(s, u, options.server, options.secure_cookies);
  }

  // A turn among the pages that hold a whole take, or the 503 to answer without one.
  std::shared_ptr<void> TakePageTurn(const User& u, std::optional<Response>& busy) {
    auto turn = take_pages.Enter(kTakePageWait);
    if (!turn) {
      busy = ErrorPage(
          503,
          "The portal is reading as many long takes as it may at once; try again in a few seconds.",
          &u);
      busy->Header("Retry-After", "5");
    }
    return turn;
  }

  Response Route(const Request& req);

  // Who the cookie says; nullopt (and `denied` set) when nobody is signed in.
  std::optional<User> SignedIn(const Request& req, Response& denied) const;
  // For a state-changing request: the form's (or header's) CSRF token and, when the browser says,
  // the origin. Returns an error page, or nullopt when the request may go ahead.
  std::optional<Response> CheckCsrf(const Request& req, const User& u,
                                    const std::string& sent) const;
  bool SameOrigin(const Request& req) const;

  Response LoginForm(const Request& req, int status, const std::string& error);
  Response Login(const Request& req);
  Response Logout(const Request& req, const User& u);
  Response PasswordForm(const User& u, int status, const std::string& message, bool ok);
  Response Password(const Request& req, const User& u);
  Response Patients(const Request& req, const User& u);
  // The figures of the patients' list for `patients`, by id, in calls of at most
  // kOverviewBatch; a patient whose figures could not be read has none.
  std::map<std::int64_t, v1::PatientOverview> Overviews(const User& u,
                                                        const std::vector<std::int64_t>& patients,
                                                        std::int64_t since_unix);
  // One row of the patients' list: the patient's last session, how many this week, their scores,
  // their adherence to the programme and why they need attention; `reasons` is how many. Without
  // `o` (the server could not say), the name alone.
  static View PatientRow(const v1::Account& a, const v1::PatientOverview* o, std::size_t* reasons,
                         double* four_weeks, const AttentionThresholds& attention);
  Response Patient(const User& u, std::int64_t id);
  // The parts of a patient's page (templates/patient.html), each from its own calls, into `view`.
  std::string PatientName(const User& u, std::int64_t id);
  void LiveNotice(const User& u, std::int64_t id, View& view);
  void ProgressSection(const User& u, std::int64_t id, const std::vector<v1::Routine>& all,
                       View& view);
  void AssignedSection(const User& u, std::int64_t id, const std::vector<v1::Routine>& all,
                       View& view);
  void ProgrammePart(const User& u, std::int64_t id, const std::vector<v1::Routine>& all,
                     View& view);
  Response Prescribe(const Request& req, const User& u, std::int64_t patient);
  Response AssignRoutine(const Request& req, const User& u, std::int64_t patient);
  Response SessionPage(const User& u, std::int64_t id);
  Response Download(const Request& req, const User& u, std::int64_t id);
  Response LivePage(const User& u, std::int64_t id);
  Response LiveEvents(const User& u, std::int64_t id);
  Response Calibrate(const Request& req, const User& u, std::int64_t id);
  Response Admin(const User& u, const std::string& notice, const std::string& error,
                 int status = 200);
  Response CreateAccount(const Request& req, const User& u);
  Response Assign(const Request& req, const User& u);
  Response UploadRoutine(const Request& req, const User& u);
  // The routine editor (routine_editor.h) and the routines page it saves to.
  Response RoutinesPage(const Request& req, const User& u);
  Response EditorForSession(const Request& req, const User& u, std::int64_t id);
  Response EditorSubmit(const Request& req, const User& u, std::int64_t id);
  Response EditorTimeline(const Request& req, const User& u, std::int64_t id);
  // The session's take and what the editor's page shows beside the form; an error page when the
  // session cannot be read.
  std::optional<Response> LoadEditor(const User& u, std::int64_t id, Take& take, EditorPage& page);
  Response EditorPageFor(const User& u, int status, const EditorPage& page) const;

  std::vector<v1::Routine> AllRoutines(const User& u) const {
    v1::ListRoutinesResponse resp;
    if (!routines->ListRoutines(Call(u.token).get(), v1::ListRoutinesRequest(), &resp).ok())
      return {};
    return {resp.routines().begin(), resp.routines().end()};
  }
};

std::optional<User> Portal::Impl::SignedIn(const Request& req, Response& denied) const {
  const std::string& token = req.Cookie(CookieName(kTokenCookie, options.secure_cookies));
  if (!PlausibleToken(token)) {
    denied = Redirect("/login");
    return std::nullopt;
  }
  User u;
  u.token = token;
  grpc::Status s = accounts->WhoAmI(Call(token).get(), v1::WhoAmIRequest(), &u.account);
  if (!s.ok()) {
    denied = Status(s, nullptr);
    return std::nullopt;
  }
  u.csrf = CsrfTokenFor(token);
  return u;
}

bool Portal::Impl::SameOrigin(const Request& req) const {
  // Browsers send these on every cross-site POST; a request without them (curl, a test) is judged
  // by its CSRF token alone.
  const std::string& site = req.Header("sec-fetch-site");
  if (!site.empty() && site != "same-origin" && site != "none") return false;
  const std::string& origin = req.Header("origin");
  if (origin.empty()) return true;
  const std::string expected =
      std::string(req.secure ? "https://" : "http://") + req.Header("host");
  return origin == expected;
}

std::optional<Response> Portal::Impl::CheckCsrf(const Request& req, const User& u,
                                                const std::string& sent) const {
  if (!SameOrigin(req))
    return ErrorPage(403, "This request came from another site, so it was refused.", &u);
  if (!client::SameSecret(sent, u.csrf)) {
    return ErrorPage(
        403,
        "This form has expired or did not come from this portal (its CSRF token is wrong). "
        "Open the page again and repeat.",
        &u);
  }
  return std::nullopt;
}

Response Portal::Impl::LoginForm(const Request& req, int status, const std::string& error) {
  // The sign-in form's own CSRF token, bound to a random cookie: a page elsewhere cannot sign the
  // browser in to an account of its choosing.
  std::string nonce = req.Cookie(CookieName(kLoginCookie, options.secure_cookies));
  const bool fresh =
      nonce.size() != 64 ||
      !std::all_of(nonce.begin(), nonce.end(), [](unsigned char c) { return std::isxdigit(c); });
  if (fresh) nonce = RandomHex(32);
  View view;
  Optional(view, "error", error);
  view.set("login_csrf", CsrfTokenFor("login:" + nonce));
  view.set("name", req.Form("name").substr(0, kMaxNameBytes));
  Response r = Page(status, "Sign in", "login", std::move(view), nullptr);
  if (fresh) {
    r.Header("Set-Cookie", CookieName(kLoginCookie, options.secure_cookies) + "=" + nonce +
                               CookieAttributes(options.secure_cookies) + "; Max-Age=3600");
  }
  return r;
}

Response Portal::Impl::Login(const Request& req) {
  const std::string& nonce = req.Cookie(CookieName(kLoginCookie, options.secure_cookies));
  if (nonce.size() != 64 || !SameOrigin(req) ||
      !client::SameSecret(req.Form(kCsrfField), CsrfTokenFor("login:" + nonce))) {
    return LoginForm(
        req, 403,
        "This sign-in form has expired or did not come from this portal. Please sign in again.");
  }
  const std::string& name = req.Form("name");
  const std::string& password = req.Form("password");
  // One message for every wrong name and password, whatever the reason, so the page does not
  // tell which names exist.
  const std::string wrong = "The name or password is wrong.";
  if (name.empty() || name.size() > kMaxNameBytes || password.empty() ||
      password.size() > kMaxPasswordBytes) {
    return LoginForm(req, 401, wrong);
  }
  v1::LoginRequest lreq;
  lreq.set_name(name);
  lreq.set_password(password);
  v1::LoginResponse resp;
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + kCallDeadline);
  grpc::Status s = accounts->Login(ctx.get(), lreq, &resp);
  if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
    return LoginForm(req, 429,
                     "Too many failed sign-ins with this name. Wait a minute, then try again.");
  }
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE ||
      s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    return LoginForm(req, 503, "The session server did not answer. Try again shortly.");
  }
  if (!s.ok() || !PlausibleToken(resp.token())) return LoginForm(req, 401, wrong);
  Response r = Redirect("/");
  const std::int64_t max_age = std::max<std::int64_t>(1, resp.expires_unix() - NowUnix());
  r.Header("Set-Cookie", CookieName(kTokenCookie, options.secure_cookies) + "=" + resp.token() +
                             CookieAttributes(options.secure_cookies) +
                             "; Max-Age=" + std::to_string(max_age));
  r.Header("Set-Cookie", CookieName(kLoginCookie, options.secure_cookies) + "=" +
                             CookieAttributes(options.secure_cookies) + "; Max-Age=0");
  return r;
}

Response Portal::Impl::Logout(const Request& req, const User& u) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  v1::LogoutResponse resp;
  accounts->Logout(Call(u.token).get(), v1::LogoutRequest(), &resp);  // the cookie goes either way
  return SignedOut(options.secure_cookies);
}

Response Portal::Impl::PasswordForm(const User& u, int status, const std::string& message,
                                    bool ok) {
  View view;
  Optional(view, "message", message);
  view.set("ok", ok);
  return Page(status, "Change password", "password", std::move(view), &u);
}

Response Portal::Impl::Password(const Request& req, const User& u) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  if (req.Form("new") != req.Form("again"))
    return PasswordForm(u, 400, "The two new passwords differ.", false);
  v1::ChangePasswordRequest creq;
  creq.set_old_password(req.Form("old"));
  creq.set_new_password(req.Form("new"));
  v1::ChangePasswordResponse resp;
  grpc::Status s = accounts->ChangePassword(Call(u.token).get(), creq, &resp);
  // The server says PERMISSION_DENIED for a wrong current password; UNAUTHENTICATED means the
  // sign-in itself has ended, which Status() turns into the sign-in page.
  if (s.error_code() == grpc::StatusCode::PERMISSION_DENIED) {
    return PasswordForm(u, 400, "The current password is wrong.", false);
  }
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT)
    return PasswordForm(u, 400, s.error_message(), false);
  if (!s.ok()) return Status(s, &u);
  return PasswordForm(u, 200, "Your password is changed.", true);
}

Response Portal::Impl::Patients(const Request& req, const User& u) {
  if (!u.staff()) return Redirect("/patients/" + std::to_string(u.account.id()));
  const std::string q = req.Query("q");
  if (q.size() > kMaxSearchBytes)
    return ErrorPage(400, "The search is longer than 64 characters.", &u);
  v1::ListAccountsRequest areq;
  areq.set_role(v1::ROLE_PLAYER);
  v1::ListAccountsResponse list;
  if (grpc::Status s = accounts->ListAccounts(Call(u.token).get(), areq, &list); !s.ok())
    return Status(s, &u);
  const std::string needle = Lower(q);
  std::vector<const v1::Account*> shown;
  std::vector<std::int64_t> ids;
  for (const v1::Account& a : list.accounts()) {
    if (!needle.empty() && Lower(a.name()).find(needle) == std::string::npos &&
        Lower(a.display_name()).find(needle) == std::string::npos) {
      continue;
    }
    shown.push_back(&a);
    ids.push_back(a.id());
  }
  const std::map<std::int64_t, v1::PatientOverview> overviews =
      Overviews(u, ids, NowUnix() - kWeekS);
  struct Ranked {
    std::size_t reasons;
    double four_weeks;
    std::string name;
    View row;
  };
  std::vector<Ranked> ranked;
  ranked.reserve(shown.size());
  for (const v1::Account* a : shown) {
    Ranked r{0, 100, a->name(), {}};
    const auto o = overviews.find(a->id());
    r.row = PatientRow(*a, o == overviews.end() ? nullptr : &o->second, &r.reasons, &r.four_weeks,
                       options.attention);
    ranked.push_back(std::move(r));
  }
  // Who needs attention first (docs/programme.md, "Who needs attention"): the most reasons, then
  // the lowest adherence over four weeks, then by name.
  std::stable_sort(ranked.begin(), ranked.end(), [](const Ranked& x, const Ranked& y) {
    if (x.reasons != y.reasons) return x.reasons > y.reasons;
    if (x.four_weeks != y.four_weeks) return x.four_weeks < y.four_weeks;
    return x.name < y.name;
  });
  ViewList rows;
  for (Ranked& r : ranked) rows.push_back(std::move(r.row));
  View view;
  Optional(view, "q", q);
  view.set("admin", u.admin());
  view.set("any", !rows.empty());
  view.set("patients", rows);
  return Page(200, "Patients", "patients", std::move(view), &u);
}

std::map<std::int64_t, v1::PatientOverview> Portal::Impl::Overviews(
    const User& u, const std::vector<std::int64_t>& patients, std::int64_t since_unix) {
  std::map<std::int64_t, v1::PatientOverview> out;
  // The overviews of patients[first, last) into `resp`.
  const auto ask = [&](std::size_t first, std::size_t last,
                       v1::ListPatientOverviewsResponse* resp) {
    v1::ListPatientOverviewsRequest req;
    req.set_since_unix(since_unix);
    for (std::size_t i = first; i < last; ++i) req.add_patient_ids(patients[i]);
    return programmes->ListPatientOverviews(Call(u.token).get(), req, resp);
  };
  for (std::size_t at = 0; at < patients.size(); at += kOverviewBatch) {
    const std::size_t end = std::min(patients.size(), at + kOverviewBatch);
    v1::ListPatientOverviewsResponse resp;
    const grpc::Status s = ask(at, end, &resp);
    // An older server has no overviews: the rows say nothing but the names.
    if (s.error_code() == grpc::StatusCode::UNIMPLEMENTED) return out;
    if (!s.ok()) {
      // All or nothing: one patient the call could not answer for (unassigned since the list
      // was read, say) costs only their own row's figures, asked for one at a time.
      for (std::size_t i = at; i < end; ++i) {
        v1::ListPatientOverviewsResponse alone;
        if (ask(i, i + 1, &alone).ok() && alone.patients_size() == 1)
          resp.add_patients()->Swap(alone.mutable_patients(0));
      }
    }
    for (v1::PatientOverview& o : *resp.mutable_patients()) {
      const std::int64_t id = o.patient_id();
      out[id] = std::move(o);
    }
  }
  return out;
}

View Portal::Impl::PatientRow(const v1::Account& a, const v1::PatientOverview* o,
                              std::size_t* reasons, double* four_weeks,
                              const AttentionThresholds& attention) {
  View row =
      ViewObject{{"id", std::to_string(a.id())}, {"shown_as", NameOf(a)}, {"name", a.name()}};
  if (!o) return row;
  if (o->newest_state() != v1::SESSION_STATE_UNSPECIFIED) {
    row.set("last", client::DateText(o->newest_started_unix()) + ", " +
                        v1::SessionStateName(o->newest_state()));
  }
  row.set("this_week", std::to_string(o->sessions_since()));
  row.set("spark", Sparkline({o->recent_scores().begin(), o->recent_scores().end()}));
  const v1::Programme& programme = o->programme();
  const Attention why_now = AttentionOf(programme, attention);
  ViewList why;
  for (const std::string& reason : why_now.reasons) why.push_back(reason);
  row.set("attention", why);
  *reasons = why_now.reasons.size();
  if (programme.has_current()) {
    row.set("adherence",
            Score(programme.week_percent()) + "% / " + Score(programme.four_weeks_percent()) + "%");
    *four_weeks = programme.four_weeks_percent();
  }
  return row;
}

namespace {

// The routine of `id` among `all`; nullptr when there is none.
const v1::Routine* RoutineIn(const std::vector<v1::Routine>& all, const std::string& id) {
  for (const v1::Routine& r : all) {
    if (r.id() == id) return &r;
  }
  return nullptr;
}

// The sessions, newest first.
ViewList SessionRows(const v1::ListSessionsResponse& list, const std::vector<v1::Routine>& all) {
  std::vector<v1::Session> sorted(list.sessions().begin(), list.sessions().end());
  std::sort(sorted.begin(), sorted.end(), [](const v1::Session& a, const v1::Session& b) {
    return a.started_unix() > b.started_unix();
  });
  ViewList rows;
  for (const v1::Session& s : sorted) {
    const v1::Routine* r = RoutineIn(all, s.routine_id());
    rows.push_back(SessionRow(s, r ? r->title() : s.routine_id(),
                              r ? static_cast<std::size_t>(r->milestones_size()) : 0));
  }
  return rows;
}

// The milestone poses of one session's feedback, titled from its routine when known.
ViewList PoseRows(const Feedback& fb, const v1::Routine* r) {
  ViewList rows;
  for (const SegmentFeedback& s : fb.segments) {
    const std::string title = r && s.index >= 1 && static_cast<int>(s.index) <= r->milestones_size()
                                  ? r->milestones(static_cast<int>(s.index) - 1).title()
                                  : "milestone " + std::to_string(s.index);
    rows.push_back(ViewObject{{"index", std::to_string(s.index)},
                              {"title", title},
                              {"skipped", s.skipped},
                              {"score", Score(s.score)},
                              {"pose", Score(s.pose.score)},
                              {"timing", Score(s.timing.score)},
                              {"smoothness", Score(s.smoothness.score)}});
  }
  return rows;
}

}  // namespace

std::string Portal::Impl::PatientName(const User& u, std::int64_t id) {
  if (u.account.id() == id) return NameOf(u.account);
  v1::ListAccountsResponse accounts_resp;
  v1::ListAccountsRequest areq;
  areq.set_role(v1::ROLE_PLAYER);
  if (accounts->ListAccounts(Call(u.token).get(), areq, &accounts_resp).ok()) {
    for (const v1::Account& a : accounts_resp.accounts()) {
      if (a.id() == id) return NameOf(a);
    }
  }
  return "Patient " + std::to_string(id);
}

void Portal::Impl::LiveNotice(const User& u, std::int64_t id, View& view) {
  v1::GetCurrentSessionRequest creq;
  creq.set_patient_id(id);
  v1::Session current;
  if (!sessions->GetCurrentSession(Call(u.token).get(), creq, &current).ok() ||
      current.state() != v1::SESSION_STATE_ACTIVE) {
    return;
  }
  view.set("live", ViewObject{{"id", std::to_string(current.id())},
                              {"mode", v1::SessionModeName(current.mode())}});
}

void Portal::Impl::ProgressSection(const User& u, std::int64_t id,
                                   const std::vector<v1::Routine>& all, View& view) {
  v1::GetProgressRequest preq;
  preq.set_patient_id(id);
  v1::GetProgressResponse progress;
  if (!history->GetProgress(Call(u.token).get(), preq, &progress).ok() ||
      progress.points_size() == 0) {
    return;
  }
  std::vector<client::ProgressEntry> entries;
  for (const auto& p : progress.points()) {
    entries.push_back({client::DateText(p.started_unix()), p.score(), p.pose_score(),
                       p.timing_score(), p.smoothness_score()});
  }
  // The chart is the shared report's markup (emotion/client/report.h), from its template.
  View section = ViewObject{{"chart", client::ProgressChart("progress-chart", entries)}};
  const auto& latest = progress.points(progress.points_size() - 1);
  v1::GetSessionRequest freq;
  freq.set_session_id(latest.session_id());
  v1::FeedbackResponse fresp;
  if (history->GetFeedback(Call(u.token).get(), freq, &fresp).ok()) {
    if (auto fb = FeedbackFromJson(fresp.json()); fb.ok()) {
      const ViewList poses = PoseRows(*fb, RoutineIn(all, latest.routine_id()));
      section.set("has_poses", !poses.empty());
      section.set("poses", poses);
      section.set("date", client::DateText(latest.started_unix()));
    }
  }
  view.set("progress", section);
}

void Portal::Impl::AssignedSection(const User& u, std::int64_t id,
                                   const std::vector<v1::Routine>& all, View& view) {
  v1::ListRoutinesRequest rreq;
  rreq.set_patient_id(id);
  v1::ListRoutinesResponse assigned;
  if (routines->ListRoutines(Call(u.token).get(), rreq, &assigned).ok()) {
    ViewList rows;
    for (const v1::Routine& r : assigned.routines()) rows.push_back(RoutineRow(r));
    view.set("assigned_known", true);
    view.set("any_assigned", !rows.empty());
    view.set("assigned", rows);
  }
  if (!u.staff()) return;
  ViewList assignable;
  for (const v1::Routine& r : all) {
    const bool has = std::any_of(assigned.routines().begin(), assigned.routines().end(),
                                 [&](const v1::Routine& a) { return a.id() == r.id(); });
    if (!has) assignable.push_back(RoutineRow(r));
  }
  view.set("can_assign", !assignable.empty());
  view.set("assignable", assignable);
}

Response Portal::Impl::Patient(const User& u, std::int64_t id) {
  // The server decides whether the caller may see this patient: their sessions come first.
  v1::ListSessionsRequest sreq;
  sreq.set_patient_id(id);
  v1::ListSessionsResponse list;
  if (grpc::Status s = history->ListSessions(Call(u.token).get(), sreq, &list); !s.ok())
    return Status(s, &u);
  const std::string name = PatientName(u, id);
  const std::vector<v1::Routine> all = AllRoutines(u);
  View view;
  view.set("name", name);
  view.set("patient_id", std::to_string(id));
  const ViewList rows = SessionRows(list, all);
  view.set("any_sessions", !rows.empty());
  view.set("sessions", rows);
  LiveNotice(u, id, view);
  ProgressSection(u, id, all, view);
  ProgrammePart(u, id, all, view);
  AssignedSection(u, id, all, view);
  return Page(200, name, "patient", std::move(view), &u);
}

void Portal::Impl::ProgrammePart(const User& u, std::int64_t id,
                                 const std::vector<v1::Routine>& all, View& view) {
  v1::GetProgrammeRequest preq;
  preq.set_patient_id(id);
  v1::Programme programme;
  v1::ListPrescriptionsRequest lreq;
  lreq.set_patient_id(id);
  v1::ListPrescriptionsResponse versions;
  // An older server has no programmes: the page shows none.
  if (!programmes->GetProgramme(Call(u.token).get(), preq, &programme).ok() ||
      !programmes->ListPrescriptions(Call(u.token).get(), lreq, &versions).ok()) {
    return;
  }
  std::vector<std::pair<std::string, std::string>> offered;
  offered.reserve(all.size());
  for (const v1::Routine& r : all) offered.emplace_back(r.id(), r.title());
  view.set("programme",
           ProgrammeSection(programme, {versions.versions().begin(), versions.versions().end()},
                            offered));
  view.set("can_prescribe", u.staff());
}

Response Portal::Impl::Prescribe(const Request& req, const User& u, std::int64_t patient) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  if (!u.staff()) return ErrorPage(403, "Only a therapist or an administrator prescribes.", &u);
  auto prescription = PrescriptionFromForm(
      [&](const std::string& name) -> const std::string& { return req.Form(name); });
  if (!prescription.ok()) return ErrorPage(400, prescription.status().message(), &u);
  v1::PrescribeRequest preq;
  preq.set_patient_id(patient);
  *preq.mutable_prescription() = std::move(*prescription);
  v1::PrescriptionVersion stored;
  const grpc::Status s = programmes->Prescribe(Call(u.token).get(), preq, &stored);
  // The server names the field that breaks a rule ("until: 2027-01-03 is before ...").
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
      s.error_code() == grpc::StatusCode::NOT_FOUND) {
    return ErrorPage(400, "The prescription was not saved: " + s.error_message(), &u);
  }
  if (!s.ok()) return Status(s, &u);
  return Redirect("/patients/" + std::to_string(patient));
}

Response Portal::Impl::AssignRoutine(const Request& req, const User& u, std::int64_t patient) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  const std::string& routine = req.Form("routine");
  if (routine.empty() || routine.size() > 128)
    return ErrorPage(400, "Choose a routine to assign.", &u);
  v1::AssignRoutineRequest areq;
  areq.set_patient_id(patient);
  areq.set_routine_id(routine);
  v1::AssignRoutineResponse resp;
  if (grpc::Status s = routines->AssignRoutine(Call(u.token).get(), areq, &resp); !s.ok())
    return Status(s, &u);
  return Redirect("/patients/" + std::to_string(patient));
}

Response Portal::Impl::SessionPage(const User& u, std::int64_t id) {
  v1::GetSessionRequest sreq;
  sreq.set_session_id(id);
  v1::Session session;
  if (grpc::Status s = history->GetSession(Call(u.token).get(), sreq, &session); !s.ok())
    return Status(s, &u);
  const std::string sid = std::to_string(id);
  View view = SessionView(session);
  view.set("make_routine", u.staff() && session.frame_count() > 1);
  view.set("state", v1::SessionStateName(session.state()));
  if (session.state() != v1::SESSION_STATE_FINISHED) {
    view.set("active", session.state() == v1::SESSION_STATE_ACTIVE);
    view.set("has_frames", session.frame_count() > 0);
    return Page(200, "Session " + sid, "session", std::move(view), &u);
  }
  std::optional<Response> busy;
  const auto turn = TakePageTurn(u, busy);
  if (!turn) return *busy;
  client::ReportInput in;
  client::ReportError error;
  if (!client::FetchReport(options.channel, u.token, id, in, error)) {
    if (!error.status.ok()) return Status(error.status, &u);
    return ErrorPage(502, "The session's record does not read: " + error.message, &u);
  }
  view.set("patient", in.patient);
  view.set("routine", in.routine ? in.routine->title : session.routine_id());
  view.set("date", in.date);
  view.set("mode", v1::SessionModeName(session.mode()));
  // The shared report's markup (emotion/client/report.h), from its templates.
  view.set("report", client::RenderReportBody(in));
  return Page(200, "Session " + sid, "session", std::move(view), &u);
}

Response Portal::Impl::Download(const Request& req, const User& u, std::int64_t id) {
  const std::string& format = req.Query("format");
  if (format != "csv" && format != "bvh" && format != "opensense" && format != "take") {
    return ErrorPage(400, "The format must be csv, bvh, opensense or take.", &u);
  }
  // The server pages the take out (History.ExportTakeStream); the first chunk answers whether the
  // caller may have it, so a refusal is still a proper page, not a broken download.
  auto ctx = std::make_shared<grpc::ClientContext>();
  v1::Authorize(*ctx, u.token);
  ctx->set_deadline(std::chrono::system_clock::now() + kExportDeadline);
  v1::ExportTakeRequest ereq;
  ereq.set_session_id(id);
  ereq.set_format(format);
  std::shared_ptr<grpc::ClientReader<v1::ExportTakeChunk>> reader(
      history->ExportTakeStream(ctx.get(), ereq));
  auto first = std::make_shared<v1::ExportTakeChunk>();
  if (!reader->Read(first.get())) {
    grpc::Status s = reader->Finish();
    if (s.ok()) return ErrorPage(502, "The server sent an empty export.", &u);
    return Status(s, &u);
  }
  std::string file = first->file_name();
  file.erase(std::remove_if(file.begin(), file.end(),
                            [](unsigned char c) {
                              return !(std::isalnum(c) || c == '.' || c == '-' || c == '_');
                            }),
             file.end());
  if (file.empty())
    file = "session-" + std::to_string(id) + "." + (format == "opensense" ? "sto" : format);
  Response r;
  r.content_type = format == "csv"                            ? "text/csv; charset=utf-8"
                   : format == "bvh" || format == "opensense" ? "text/plain; charset=utf-8"
                                                              : "application/octet-stream";
  r.Header("Content-Disposition", "attachment; filename=\"" + file + "\"");
  r.stream = [ctx, reader, first](BodySink& sink) {
    sink.OnClose([ctx] { ctx->TryCancel(); });
    bool ok = true;
    v1::ExportTakeChunk chunk = std::move(*first);
    do {
      const std::string& data = chunk.data();
      for (std::size_t at = 0; ok && at < data.size(); at += kDownloadChunk) {
        ok = sink.Write(std::string_view(data).substr(at, kDownloadChunk));
      }
    } while (ok && reader->Read(&chunk));
    if (!ok) ctx->TryCancel();
    // A failure half way leaves the download short: chunked encoding ends without its last chunk,
    // so the browser reports it as failed rather than keeping a cut file.
    grpc::Status s = reader->Finish();
    if (!s.ok()) throw std::runtime_error("the export of session stopped: " + s.error_message());
  };
  return r;
}

Response Portal::Impl::LivePage(const User& u, std::int64_t id) {
  v1::GetSessionRequest sreq;
  sreq.set_session_id(id);
  v1::Session session;
  if (grpc::Status s = history->GetSession(Call(u.token).get(), sreq, &session); !s.ok())
    return Status(s, &u);
  std::string titles = "[";
  std::size_t milestones = 0;
  for (const v1::Routine& r : AllRoutines(u)) {
    if (r.id() != session.routine_id()) continue;
    for (const v1::Milestone& ms : r.milestones()) {
      titles += (titles.size() > 1 ? "," : "") + JsonString(ms.title());
      ++milestones;
    }
  }
  titles += "]";
  std::string segments = "[";
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    segments +=
        (s ? "," : "") + JsonString(std::string(SegmentSpokenName(static_cast<Segment>(s))));
  }
  segments += "]";
  View view = SessionView(session);
  view.set("segments_json", segments);  // JSON in an attribute: the template escapes it
  view.set("milestones_json", titles);
  view.set("completed", std::to_string(session.milestones_completed()));
  view.set("milestones", std::to_string(milestones));
  view.set("state", v1::SessionStateName(session.state()));
  return Page(200, "Live session " + std::to_string(id), "live", std::move(view), &u,
              {"body.js", "live.js"});
}

Response Portal::Impl::LiveEvents(const User& u, std::int64_t id) {
  v1::GetSessionRequest sreq;
  sreq.set_session_id(id);
  v1::Session session;
  if (grpc::Status s = history->GetSession(Call(u.token).get(), sreq, &session); !s.ok()) {
    if (s.error_code() != grpc::StatusCode::UNAUTHENTICATED) return Status(s, &u);
    Response r;  // an event stream cannot follow a redirect to a form
    r.status = 401;
    r.content_type = "text/plain; charset=utf-8";
    r.body = "Not signed in.\n";
    return r;
  }
  Response r;
  r.content_type = "text/event-stream";
  r.keepalive = ": keepalive\n\n";
  r.Header("X-Accel-Buffering", "no");
  const float rate = options.live_rate_hz;
  const std::string token = u.token;
  v1::Sessions::Stub* home = sessions.get();
  r.stream = [home, server = options.server, ca_pem = options.ca_pem, token, id,
              rate](BodySink& sink) {
    // A replica that does not run the session names the one that does, and the watch goes there
    // at once: the browser sees one stream whichever replica --server reaches.
    client::StreamRoute route(server);
    std::unique_ptr<v1::Sessions::Stub> at_replica;  // to route.target() while it is not home
    const BodyDimensions body = DrawnBody();
    bool open = sink.Write("retry: 3000\n\n");
    grpc::Status s;
    while (open) {
      auto ctx = std::make_shared<grpc::ClientContext>();
      v1::Authorize(*ctx, token);
      sink.OnClose([ctx] { ctx->TryCancel(); });  // in place of the last stream's
      v1::WatchRequest wreq;
      wreq.set_session_id(id);
      wreq.set_max_event_rate_hz(rate);
      wreq.set_every_frame(true);  // the player's frames in between come along (earlier_player)
      auto reader = (at_replica ? at_replica.get() : home)->Watch(ctx.get(), wreq);
      v1::WatchEvent event;
      while (open && reader->Read(&event)) {
        route.Settled();  // it answered: this replica runs the session
        const std::string text = EncodeLiveEvent(event, body);
        if (!text.empty()) open = sink.Write(text);
      }
      if (!open) ctx->TryCancel();
      s = reader->Finish();
      const std::string was = route.target();
      if (!open || !route.Follow(*ctx, s)) break;
      if (route.at_home()) {
        at_replica.reset();
      } else if (route.target() != was) {
        v1::ChannelOptions channel;
        channel.server = route.target();
        channel.ca_pem = ca_pem;
        at_replica = v1::Sessions::NewStub(v1::OpenChannel(channel));
      }
    }
    if (open) {
      sink.Write(EncodeLiveEnd(s.ok() ? "The session is over."
                                      : "The live stream stopped: " + s.error_message()));
    }
  };
  return r;
}

Response Portal::Impl::Calibrate(const Request& req, const User& u, std::int64_t id) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  const std::string& kind = req.Form("kind");
  if (kind != "heading" && kind != "full")
    return ErrorPage(400, "The reset must be heading or full.", &u);
  v1::CalibrationRequest creq;
  creq.set_session_id(id);
  creq.set_kind(kind == "full" ? v1::CALIBRATION_KIND_FULL_RESET
                               : v1::CALIBRATION_KIND_HEADING_RESET);
  creq.set_countdown_s(kind == "full" ? 3 : 0);
  v1::CalibrationResponse resp;
  if (grpc::Status s = sessions->RequestCalibration(Call(u.token).get(), creq, &resp); !s.ok())
    return Status(s, &u);
  const std::string said =
      resp.delivered() ? "The " + kind + " reset is on its way to the player's agent."
                       : "No capture agent is connected to this session, so nothing was reset.";
  if (req.Header("x-requested-with") == "fetch") {
    Response r;
    r.content_type = "text/plain; charset=utf-8";
    r.body = said;
    return r;
  }
  return Redirect("/live/" + std::to_string(id));
}

Response Portal::Impl::Admin(const User& u, const std::string& notice, const std::string& error,
                             int status) {
  if (!u.admin())
    return ErrorPage(403, "Only an administrator may manage accounts and routines.", &u);
  v1::ListAccountsResponse list;
  if (grpc::Status s =
          accounts->ListAccounts(Call(u.token).get(), v1::ListAccountsRequest(), &list);
      !s.ok()) {
    return Status(s, &u);
  }
  View view;
  Optional(view, "notice", notice);
  Optional(view, "error", error);
  ViewList accounts_rows, therapists, players;
  for (const v1::Account& a : list.accounts()) {
    View row = ViewObject{{"id", std::to_string(a.id())},
                          {"name", a.name()},
                          {"display_name", a.display_name()},
                          {"shown_as", NameOf(a)},
                          {"role", v1::RoleName(a.role())}};
    if (a.role() == v1::ROLE_THERAPIST) therapists.push_back(row);
    if (a.role() == v1::ROLE_PLAYER) players.push_back(row);
    accounts_rows.push_back(std::move(row));
  }
  view.set("accounts", accounts_rows);
  view.set("therapists", therapists);
  view.set("players", players);
  ViewList routine_rows;
  for (const v1::Routine& r : AllRoutines(u)) routine_rows.push_back(RoutineRow(r));
  view.set("routines", routine_rows);
  view.set("upload_path", kUploadPath);
  return Page(status, "Administration", "admin", std::move(view), &u);
}

Response Portal::Impl::CreateAccount(const Request& req, const User& u) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  const std::string& role = req.Form("role");
  v1::RegisterRequest rreq;
  rreq.set_name(req.Form("name"));
  rreq.set_password(req.Form("password"));
  rreq.set_display_name(req.Form("display_name"));
  rreq.set_role(role == "player"      ? v1::ROLE_PLAYER
                : role == "therapist" ? v1::ROLE_THERAPIST
                : role == "admin"     ? v1::ROLE_ADMIN
                                      : v1::ROLE_UNSPECIFIED);
  if (rreq.role() == v1::ROLE_UNSPECIFIED)
    return Admin(u, "", "The role must be player, therapist or admin.", 400);
  v1::Account created;
  grpc::Status s = accounts->Register(Call(u.token).get(), rreq, &created);
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
      s.error_code() == grpc::StatusCode::ALREADY_EXISTS) {
    return Admin(u, "", s.error_message(),
                 s.error_code() == grpc::StatusCode::ALREADY_EXISTS ? 409 : 400);
  }
  if (!s.ok()) return Status(s, &u);
  return Admin(u,
               "Created " + std::string(v1::RoleName(created.role())) + " " + created.name() +
                   " (number " + std::to_string(created.id()) + ").",
               "");
}

Response Portal::Impl::Assign(const Request& req, const User& u) {
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  std::int64_t therapist = 0, patient = 0;
  if (!ParseId(req.Form("therapist"), therapist) || !ParseId(req.Form("patient"), patient)) {
    return Admin(u, "", "Choose a therapist and a patient.", 400);
  }
  v1::AssignPatientRequest areq;
  areq.set_therapist_id(therapist);
  areq.set_patient_id(patient);
  v1::AssignPatientResponse resp;
  const bool assign = req.Form("action") != "unassign";
  grpc::Status s = assign ? accounts->AssignPatient(Call(u.token).get(), areq, &resp)
                          : accounts->UnassignPatient(Call(u.token).get(), areq, &resp);
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
      s.error_code() == grpc::StatusCode::NOT_FOUND) {
    return Admin(u, "", s.error_message(), 400);
  }
  if (!s.ok()) return Status(s, &u);
  return Admin(u, assign ? "Assigned." : "Unassigned.", "");
}

Response Portal::Impl::UploadRoutine(const Request& req, const User& u) {
  Result<std::vector<FormPart>> parts = ParseMultipart(req.Header("content-type"), req.body);
  if (!parts.ok())
    return ErrorPage(400, "The upload is not valid form data: " + parts.status().message(), &u);
  auto part = [&](const std::string& name) -> const FormPart* {
    for (const FormPart& p : *parts) {
      if (p.name == name) return &p;
    }
    return nullptr;
  };
  const FormPart* csrf = part(kCsrfField);
  if (auto bad = CheckCsrf(req, u, csrf ? csrf->data : std::string())) return *bad;
  const FormPart* routine = part("routine");
  const FormPart* expert = part("expert");
  if (!routine || !expert || routine->data.empty() || expert->data.empty()) {
    return Admin(u, "", "Choose both the routine file and its expert take.", 400);
  }
  if (!IsUtf8(routine->data) || !IsUtf8(routine->filename)) {
    return Admin(u, "", "The routine file is not UTF-8 text: save it as UTF-8 and upload it again.",
                 400);
  }
  v1::UploadRoutineRequest ureq;
  ureq.set_routine_file(routine->data);
  ureq.set_expert_take(expert->data);
  v1::Routine made;
  grpc::Status s =
      routines->UploadRoutine(Call(u.token, std::chrono::seconds(60)).get(), ureq, &made);
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
      s.error_code() == grpc::StatusCode::ALREADY_EXISTS) {
    return Admin(u, "", routine->filename + ": " + s.error_message(), 400);
  }
  if (!s.ok()) return Status(s, &u);
  return Admin(u, "Uploaded the routine " + made.title() + " (" + made.id() + ").", "");
}

Response Portal::Impl::RoutinesPage(const Request& req, const User& u) {
  if (!u.staff()) return ErrorPage(403, "Only a therapist or an administrator makes routines.", &u);
  View view;
  Optional(view, "saved", req.Query("saved").substr(0, 64));
  Optional(view, "assigned", req.Query("assigned").substr(0, 64));
  ViewList routine_rows;
  for (const v1::Routine& r : AllRoutines(u)) routine_rows.push_back(RoutineRow(r));
  view.set("routines", routine_rows);
  ViewList recordings;
  v1::ListSessionsRequest sreq;  // patient 0: a therapist's own expert recordings
  v1::ListSessionsResponse own;
  if (history->ListSessions(Call(u.token).get(), sreq, &own).ok()) {
    for (const v1::Session& s : own.sessions()) {
      if (s.kind() != v1::SESSION_KIND_EXPERT_RECORDING) continue;
      recordings.push_back(ViewObject{{"id", std::to_string(s.id())},
                                      {"date", client::DateText(s.started_unix())},
                                      {"routine", s.routine_id()},
                                      {"state", v1::SessionStateName(s.state())},
                                      {"editable", s.frame_count() > 1}});
    }
  }
  view.set("recordings", recordings);
  return Page(200, "Routines", "routines", std::move(view), &u);
}

std::optional<Response> Portal::Impl::LoadEditor(const User& u, std::int64_t id, Take& take,
                                                 EditorPage& page) {
  v1::GetSessionRequest sreq;
  sreq.set_session_id(id);
  v1::Session session;
  if (grpc::Status s = history->GetSession(Call(u.token).get(), sreq, &session); !s.ok()) {
    return Status(s, &u);
  }
  client::ReportError error;
  if (!client::FetchSessionTake(options.channel, u.token, id, take, error)) {
    if (!error.status.ok()) return Status(error.status, &u);
    return ErrorPage(502, "The session's take does not read: " + error.message, &u);
  }
  if (take.frames.size() < 2) {
    return ErrorPage(409,
                     "Session " + std::to_string(id) +
                         " has fewer than two frames: there is "
                         "nothing to make a routine of.",
                     &u);
  }
  page.session_id = id;
  page.heading =
      std::string(session.kind() == v1::SESSION_KIND_EXPERT_RECORDING ? "An expert recording"
                                                                      : "A session") +
      " of " + session.routine_id() + ", " + client::DateText(session.started_unix()) + " UTC, " +
      std::to_string(take.frames.size()) + " frames";
  page.duration_s = take.frames.back().time_s;
  for (const v1::Routine& r : AllRoutines(u)) page.routines.emplace_back(r.id(), r.title());
  v1::ListAccountsRequest areq;
  areq.set_role(v1::ROLE_PLAYER);
  v1::ListAccountsResponse players;
  if (accounts->ListAccounts(Call(u.token).get(), areq, &players).ok()) {
    for (const v1::Account& a : players.accounts()) page.patients.emplace_back(a.id(), NameOf(a));
  }
  for (Segment s : kAllSegments) page.worn_weights[Index(s)] = take.info.worn.Has(s) ? 1.0 : 0.0;
  return std::nullopt;
}

Response Portal::Impl::EditorPageFor(const User& u, int status, const EditorPage& page) const {
  return Page(status, "A routine from session " + std::to_string(page.session_id), "editor",
              EditorView(page), &u, {"body.js", "editor.js"});
}

Response Portal::Impl::EditorForSession(const Request& req, const User& u, std::int64_t id) {
  std::optional<Response> busy;
  const auto turn = TakePageTurn(u, busy);
  if (!turn) return *busy;
  Take take;
  EditorPage page;
  if (auto failed = LoadEditor(u, id, take, page)) return *failed;
  auto stillness = ReadStillness(req.Query("still"), req.Query("min_hold"));
  if (!stillness.ok()) return ErrorPage(400, stillness.status().message(), &u);
  AuthoringOptions options;
  options.stillness = *stillness;
  options.id = "from-session-" + std::to_string(id);
  options.title = "From session " + std::to_string(id);
  std::optional<Routine> like;
  page.like = req.Query("like").substr(0, 64);
  if (!page.like.empty()) {
    v1::GetRoutineRequest rreq;
    rreq.set_id(page.like);
    v1::Routine found;
    if (grpc::Status s = routines->GetRoutine(Call(u.token).get(), rreq, &found); !s.ok()) {
      page.error = "The routine " + page.like + " is not there to match to: " + s.error_message();
    } else if (auto parsed = ParseRoutine(found.source_text(), page.like + ".routine");
               !parsed.ok()) {
      page.error = "The routine " + page.like + " does not read: " + parsed.status().message();
    } else {
      like = std::move(*parsed);
      options.like = &*like;
    }
  }
  auto authored = AuthorRoutine(take, options);
  RoutineDraft draft;
  if (authored.ok()) {
    draft = DraftOf(*authored, take);
    std::string report = AuthoringReport(*authored, options.stillness, options.like);
    for (std::size_t at = 0; at < report.size();) {
      const std::size_t end = std::min(report.find('\n', at), report.size());
      if (end > at) page.notes.push_back(report.substr(at, end - at));
      at = end + 1;
    }
  } else {
    draft.id = options.id;
    draft.title = options.title;
    draft.start_s = take.frames.front().time_s;
    if (page.error.empty())
      page.error =
          "No milestones proposed: " + authored.status().message() + ". Add them on the timeline.";
  }
  draft.stillness = options.stillness;
  page.form = FormOf(draft);
  return EditorPageFor(u, 200, page);
}

Response Portal::Impl::EditorTimeline(const Request& req, const User& u, std::int64_t id) {
  std::optional<Response> busy;
  const auto turn = TakePageTurn(u, busy);
  if (!turn) return *busy;
  Take take;
  client::ReportError error;
  if (!client::FetchSessionTake(options.channel, u.token, id, take, error)) {
    if (!error.status.ok()) return Status(error.status, &u);
    return ErrorPage(502, "The session's take does not read: " + error.message, &u);
  }
  auto stillness = ReadStillness(req.Query("still"), req.Query("min_hold"));
  if (!stillness.ok()) return ErrorPage(400, stillness.status().message(), &u);
  Response r;
  r.content_type = "application/json";
  r.body = TimelineJson(take, *stillness, DrawnBody());
  return r;
}

Response Portal::Impl::EditorSubmit(const Request& req, const User& u, std::int64_t id) {
  std::optional<Response> busy;
  const auto turn = TakePageTurn(u, busy);
  if (!turn) return *busy;
  if (auto bad = CheckCsrf(req, u, req.Form(kCsrfField))) return *bad;
  Take take;
  EditorPage page;
  if (auto failed = LoadEditor(u, id, take, page)) return *failed;
  auto form = ReadEditorForm(req.form);
  if (!form.ok()) return ErrorPage(400, form.status().message(), &u);
  page.form = *form;
  page.like = req.Form("like").substr(0, 64);
  auto draft = DraftFromForm(*form);
  if (!draft.ok()) {
    page.error = draft.status().message();
    return EditorPageFor(u, 400, page);
  }
  auto authored = RoutineFromDraft(take, *draft);
  if (!authored.ok()) {
    page.error = authored.status().message();
    return EditorPageFor(u, 400, page);
  }
  const bool save = req.Form("action") == "save";
  v1::UploadRoutineRequest ureq;
  ureq.set_routine_file(authored->text);
  ureq.set_expert_take(EncodeTake(authored->expert));
  ureq.set_check_only(!save);
  v1::Routine made;
  grpc::Status s =
      routines->UploadRoutine(Call(u.token, std::chrono::seconds(60)).get(), ureq, &made);
  if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
      s.error_code() == grpc::StatusCode::ALREADY_EXISTS) {
    page.error = "The server refuses the routine: " + s.error_message();
    return EditorPageFor(u, s.error_code() == grpc::StatusCode::ALREADY_EXISTS ? 409 : 400, page);
  }
  if (!s.ok()) return Status(s, &u);
  for (const AuthoredRoutine::FilePoseMiss& miss : authored->file_pose_misses) {
    page.notes.push_back("Milestone " + std::to_string(miss.milestone) +
                         ": the file's angles put " + std::string(SegmentName(miss.segment)) + " " +
                         std::to_string(static_cast<int>(std::lround(miss.error_deg))) +
                         " degrees from the recording's pose; the expert take has the exact pose.");
  }
  const double seconds =
      authored->expert.frames.back().time_s - authored->expert.frames.front().time_s;
  if (!save) {
    char text[64];
    std::snprintf(text, sizeof text, "%.1f", seconds);
    page.notice = "The routine checks out: the server would take " + made.id() + ", " +
                  std::to_string(made.milestones_size()) + " milestones over an expert take of " +
                  text + " s. Nothing is saved yet.";
    return EditorPageFor(u, 200, page);
  }
  std::string to = "/routines?saved=" + UrlEncode(made.id());
  if (!form->assign.empty()) {
    std::int64_t patient = 0;
    if (!ParseId(form->assign, patient))
      return ErrorPage(400, "The patient to assign to is not a number.", &u);
    v1::AssignRoutineRequest areq;
    areq.set_patient_id(patient);
    areq.set_routine_id(made.id());
    v1::AssignRoutineResponse ignored;
    if (grpc::Status a = routines->AssignRoutine(Call(u.token).get(), areq, &ignored); !a.ok()) {
      page.error =
          "Saved the routine " + made.id() + ", but assigning it failed: " + a.error_message();
      return EditorPageFor(u, 409, page);
    }
    std::string name = form->assign;
    for (const auto& [pid, pname] : page.patients) {
      if (pid == patient) name = pname;
    }
    to += "&assigned=" + UrlEncode(name);
  }
  return Redirect(to);
}

Response Portal::Impl::Route(const Request& req) {
  const std::vector<std::string> p = SplitPath(req.path);
  const bool get = req.method == "GET" || req.method == "HEAD";
  const bool post = req.method == "POST";
  auto wrong_method = [&](const char* allow) {
    Response r =
        ErrorPage(405, "This address takes " + std::string(allow) + " requests only.", nullptr);
    r.Header("Allow", allow);
    return r;
  };

  if (p.size() == 2 && p[0] == "static") {
    if (!get) return wrong_method("GET");
    const std::optional<StaticFile> file = FindStatic(p[1]);
    if (!file) return ErrorPage(404, "There is no such file.", nullptr);
    Response r;
    r.content_type = std::string(file->content_type);
    r.body = std::string(file->body);
    r.Header("Cache-Control", "max-age=300");
    return r;
  }
  if (p.size() == 1 && p[0] == "healthz") return HealthAnswer();
  if (p.size() == 1 && p[0] == "login") {
    if (get) {
      Response ignored;
      if (PlausibleToken(req.Cookie(CookieName(kTokenCookie, options.secure_cookies))) &&
          SignedIn(req, ignored))
        return Redirect("/");
      return LoginForm(req, 200, "");
    }
    if (post) return Login(req);
    return wrong_method("GET, POST");
  }

  Response denied;
  std::optional<User> user = SignedIn(req, denied);
  if (!user) return denied;
  const User& u = *user;
  std::int64_t id = 0;
  auto bad_id = [&](const std::string& text) {
    return ErrorPage(400, "'" + text.substr(0, 24) + "' is not a number of a patient or session.",
                     &u);
  };

  if (p.empty()) {
    if (!get) return wrong_method("GET");
    return Redirect(u.staff() ? "/patients" : "/patients/" + std::to_string(u.account.id()));
  }
  if (p.size() == 1 && p[0] == "logout") return post ? Logout(req, u) : wrong_method("POST");
  if (p.size() == 1 && p[0] == "password") {
    if (get) return PasswordForm(u, 200, "", false);
    if (post) return Password(req, u);
    return wrong_method("GET, POST");
  }
  if (p[0] == "patients") {
    if (p.size() == 1) return get ? Patients(req, u) : wrong_method("GET");
    if (!ParseId(p[1], id)) return bad_id(p[1]);
    if (p.size() == 2) return get ? Patient(u, id) : wrong_method("GET");
    if (p.size() == 3 && p[2] == "routines")
      return post ? AssignRoutine(req, u, id) : wrong_method("POST");
    if (p.size() == 3 && p[2] == "programme")
      return post ? Prescribe(req, u, id) : wrong_method("POST");
  }
  if (p[0] == "sessions" && p.size() >= 2) {
    if (!ParseId(p[1], id)) return bad_id(p[1]);
    if (p.size() == 2) return get ? SessionPage(u, id) : wrong_method("GET");
    if (p.size() == 3 && p[2] == "download")
      return get ? Download(req, u, id) : wrong_method("GET");
    if (p.size() >= 3 && p[2] == "routine" && !u.staff()) {
      return ErrorPage(403, "Only a therapist or an administrator makes routines.", &u);
    }
    if (p.size() == 3 && p[2] == "routine") {
      if (get) return EditorForSession(req, u, id);
      if (post) return EditorSubmit(req, u, id);
      return wrong_method("GET, POST");
    }
    if (p.size() == 4 && p[2] == "routine" && p[3] == "timeline") {
      return get ? EditorTimeline(req, u, id) : wrong_method("GET");
    }
  }
  if (p.size() == 1 && p[0] == "routines") return get ? RoutinesPage(req, u) : wrong_method("GET");
  if (p[0] == "live" && p.size() >= 2) {
    if (!ParseId(p[1], id)) return bad_id(p[1]);
    if (p.size() == 2) return get ? LivePage(u, id) : wrong_method("GET");
    if (p.size() == 3 && p[2] == "events") return get ? LiveEvents(u, id) : wrong_method("GET");
    if (p.size() == 3 && p[2] == "calibrate")
      return post ? Calibrate(req, u, id) : wrong_method("POST");
  }
  if (p[0] == "admin") {
    if (p.size() == 1) return get ? Admin(u, "", "") : wrong_method("GET");
    if (p.size() == 2 && !post) return wrong_method("POST");
    if (p.size() == 2 && !u.admin())
      return ErrorPage(403, "Only an administrator may manage accounts and routines.", &u);
    if (p.size() == 2 && p[1] == "accounts") return CreateAccount(req, u);
    if (p.size() == 2 && p[1] == "assign") return Assign(req, u);
    if (p.size() == 2 && p[1] == "routines") return UploadRoutine(req, u);
  }
  return ErrorPage(404, "There is no page at " + req.path.substr(0, 200) + ".", &u);
}

std::string PageOfPath(const std::string& path) {
  // No page has so long a path; a request refused before any page saw it has none at all.
  if (path.size() > 512 || path.empty() || path[0] != '/') return "other";
  const std::vector<std::string> parts = SplitPath(path);
  if (parts.size() == 2 && parts[0] == "static") return "/static/*";
  std::string page;
  std::int64_t id = 0;
  for (const std::string& part : parts) page += "/" + (ParseId(part, id) ? "{id}" : part);
  if (page.empty()) page = "/";
  for (const char* known : kPages) {
    if (page == known) return page;
  }
  return "other";
}

Portal::Portal(PortalOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  if (sodium_init() < 0) throw std::runtime_error("libsodium does not initialise");
  std::string error = CheckTemplates();
  if (error.empty()) error = client::CheckReportTemplates();  // the session page's report
  if (!error.empty()) throw std::logic_error("a page template of the portal is broken: " + error);
}

Portal::~Portal() = default;

int Portal::take_pages_peak() const { return impl_->take_pages.peak(); }

namespace {

// The headers every answer of the portal carries.
Response WithPortalHeaders(Response r, bool secure_cookies) {
  r.Header("Content-Security-Policy", kCsp);
  r.Header("X-Content-Type-Options", "nosniff");
  r.Header("X-Frame-Options", "DENY");
  r.Header("Referrer-Policy", "same-origin");
  if (r.content_type.rfind("text/css", 0) != 0 && r.content_type.rfind("text/javascript", 0) != 0) {
    r.Header("Cache-Control", "no-store");
  }
  if (secure_cookies) r.Header("Strict-Transport-Security", "max-age=31536000");
  return r;
}

}  // namespace

Result<std::unique_ptr<HttpServer>> Portal::Serve(HttpOptions http) {
  ConfigureHttp(http);
  return HttpServer::Start(http, [this](const Request& r) { return Handle(r); });
}

void Portal::ConfigureHttp(HttpOptions& http) const {
  http.large_bodies[kUploadPath] = kMaxUploadBytes;
  http.may_send_large_body = [impl = impl_.get()](const std::string& cookie_header) {
    const auto cookies = ParseCookies(cookie_header);
    const auto it = cookies.find(CookieName(kTokenCookie, impl->options.secure_cookies));
    if (it == cookies.end() || !PlausibleToken(it->second)) return false;
    v1::Account account;
    return impl->accounts
               ->WhoAmI(Call(it->second, std::chrono::seconds(5)).get(), v1::WhoAmIRequest(),
                        &account)
               .ok() &&
           account.role() == v1::ROLE_ADMIN;
  };
  for (const char* path : kPasswordPaths) http.slow_lane.paths.insert(path);
  // The health check answers on the I/O thread: under page load it must not wait in line with
  // the pages (docs/benchmarks.md, "Many therapists at once").
  http.on_io_thread["/healthz"] = [secure = impl_->options.secure_cookies] {
    return WithPortalHeaders(HealthAnswer(), secure);
  };
}

Response Portal::Handle(const Request& request) {
  return WithPortalHeaders(impl_->Route(request), impl_->options.secure_cookies);
}

}  // namespace emotion::web
