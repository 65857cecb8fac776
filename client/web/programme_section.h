// The home programme on the portal's pages (docs/programme.md, docs/portal.md): who needs
// attention on the patients' list, and on a patient's page the programme today, the adherence
// chart, every version of the prescription and the form that prescribes the next. What the pages
// show is gathered here into views; the markup is templates/programme.html's.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "emotion/programme.h"
#include "emotion/v1/programme.pb.h"
#include "templates.h"

namespace emotion::web {

// The attention rules (emotion/programme.h) over what Programmes.GetProgramme answered.
Attention AttentionOf(const v1::Programme& programme, const AttentionThresholds& thresholds);

// The programme's part of a patient's page: the current version, today's figures, each routine's
// next gate, the adherence chart, every version (newest first), and the form's fields filled in
// from the current version. `routines`: the ids and titles the form offers.
View ProgrammeSection(const v1::Programme& programme,
                      const std::vector<v1::PrescriptionVersion>& versions,
                      const std::vector<std::pair<std::string, std::string>>& routines);

// The form's routine rows: that many routines prescribed at once from the portal.
inline constexpr int kFormRoutines = 3;

// The prescription the form's fields ask for (`field` gives a field's text, empty when absent),
// or what is wrong with the words, naming the field. The server checks the rules.
Result<v1::Prescription> PrescriptionFromForm(
    const std::function<const std::string&(const std::string&)>& field);

}  // namespace emotion::web
