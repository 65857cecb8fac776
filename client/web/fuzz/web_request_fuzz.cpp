// The first byte picks the parser; the rest is its input. Each must return an answer (a value or
// an error) for any bytes, within its bounds, and what it returns must hold up: a multipart
// part's data lies within the body, a decoded value is no longer than its text, and the live
// view's JSON never holds a raw '<' or an unescaped control character; the routine editor's form
// makes at most its number of rows and only finite times; text the UTF-8 check passes holds no
// byte UTF-8 never has.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "http.h"
#include "live_feed.h"
#include "multipart.h"
#include "routine_editor.h"

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view in(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 7) {
    case 0: {
      // "CONTENT-TYPE\nBODY"
      const auto nl = in.find('\n');
      const std::string_view type =
          nl == std::string_view::npos ? "multipart/form-data; boundary=b" : in.substr(0, nl);
      const std::string_view body = nl == std::string_view::npos ? in : in.substr(nl + 1);
      auto parts = emotion::web::ParseMultipart(type, body);
      if (parts.ok()) {
        std::size_t total = 0;
        for (const auto& p : *parts) total += p.data.size() + p.name.size();
        Check(total <= body.size());
        Check(parts->size() <= 16);
      }
      break;
    }
    case 1: {
      std::map<std::string, std::string> out;
      if (emotion::web::ParseUrlEncoded(in, out)) {
        Check(out.size() <= 64);
        for (const auto& [k, v] : out) Check(k.size() + v.size() <= in.size());
      }
      break;
    }
    case 2: {
      const auto cookies = emotion::web::ParseCookies(in);
      Check(cookies.size() <= 64);
      break;
    }
    case 3: {
      std::string out;
      if (emotion::web::UrlDecode(in, out)) Check(out.size() <= in.size());
      std::string again;
      Check(emotion::web::UrlDecode(emotion::web::UrlEncode(in), again) && again == in);
      break;
    }
    case 4: {
      emotion::v1::WatchEvent event;
      if (!event.ParseFromArray(in.data(), static_cast<int>(in.size()))) break;
      const std::string text =
          emotion::web::EncodeLiveEvent(event, emotion::BodyDimensions::ForHeight(1.75));
      const auto data_at = text.find("\ndata: ");
      if (text.empty()) break;
      Check(data_at != std::string::npos);
      const std::string_view json =
          std::string_view(text).substr(data_at + 7, text.size() - data_at - 9);
      for (char c : json) Check(c != '<' && c != '\n' && static_cast<unsigned char>(c) >= 0x20);
      break;
    }
    case 5: {
      // The routine editor's form: its rows, and the draft its numbers make.
      std::map<std::string, std::string> fields;
      if (!emotion::web::ParseUrlEncoded(in, fields, emotion::web::kMaxFormFields)) break;
      auto form = emotion::web::ReadEditorForm(fields);
      if (!form.ok()) break;
      Check(form->rows.size() <= emotion::kMaxDraftMilestones);
      auto draft = emotion::web::DraftFromForm(*form);
      if (draft.ok()) {
        Check(draft->milestones.size() == form->rows.size());
        for (const auto& m : draft->milestones) Check(std::isfinite(m.at_s));
      }
      break;
    }
    case 6: {
      // UTF-8 as the edge checks it: what passes has none of the bytes UTF-8 never holds.
      if (emotion::web::IsUtf8(in)) {
        for (char c : in) {
          const auto b = static_cast<unsigned char>(c);
          Check(b != 0xC0 && b != 0xC1 && b < 0xF5);
        }
      }
      break;
    }
  }
  return 0;
}
