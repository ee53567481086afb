// The files every page of `dca-master serve` loads, compiled into the binary so that the pages
// work on a cluster without network access: one style sheet (the report's and the dashboard's
// own rules) and one script that keeps a page up to date without reloading it.
#pragma once

#include <string>
#include <string_view>

namespace dca::serve {

// /assets/dca.css
const std::string& StyleSheet();
// /assets/dca.js: polls the page's data-live URL every data-interval milliseconds, swaps the
// sections whose HTML changed, and keeps <time class="ago"> elements counting.
std::string_view Script();

}  // namespace dca::serve
