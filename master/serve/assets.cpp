#include "master/serve/assets.h"

#include "master/report/sections.h"

namespace dca::serve {

namespace {

// What the dashboard adds to the report's rules: the bar on top, the runs table, progress bars,
// the live indicator, the pager.
constexpr std::string_view kDashboardStyle = R"css(
nav.top { background: #1d2733; color: #e8edf2; }
nav.top .inner { max-width: 1240px; margin: 0 auto; padding: 8px 28px; display: flex; gap: 18px;
                 align-items: center; }
nav.top a { color: #e8edf2; text-decoration: none; font-weight: 600; }
nav.top a.brand { font-size: 17px; letter-spacing: .02em; }
nav.top .crumbs { color: #aab6c3; }
nav.top .crumbs a { font-weight: 400; color: #cfd8e2; }
nav.top .spacer { flex: 1; }
.live:empty { display: none; }
.live { font-size: 12px; border-radius: 10px; padding: 1px 9px; background: #3a4654; color: #cfd8e2; }
.live.on::before { content: "\25cf "; color: #5fd17a; }
.live.off { background: #7a2b2b; color: #fff; }
a { color: #1f5fa8; }
.cards .card { flex: 1 1 170px; }
.cards .card.best { flex: 2 1 420px; }
.kind { display: inline-block; font-size: 12px; color: var(--muted); border: 1px solid var(--rule);
        border-radius: 3px; padding: 0 6px; }
.quiet { color: #b3261e; font-weight: 600; }
table.runs { width: 100%; }
table.runs td { vertical-align: middle; padding-top: 6px; padding-bottom: 6px; }
table.runs td.name a { font-weight: 600; font-size: 15px; }
.bar { position: relative; height: 8px; min-width: 120px; background: #e6eaef; border-radius: 4px;
       overflow: hidden; margin-top: 3px; }
.bar > span { position: absolute; left: 0; top: 0; bottom: 0; background: #2e8b57; }
.bar > span.failed { background: #c62828; }
.progress-line { margin: 14px 0 0; }
.progress-line .bar { height: 12px; max-width: 640px; }
.error-text { color: #b3261e; }
.pager { display: flex; gap: 6px; align-items: center; margin: 10px 0; flex-wrap: wrap; }
.pager a, .pager span { padding: 2px 9px; border: 1px solid var(--rule); border-radius: 4px;
                        text-decoration: none; }
.pager span.current { background: var(--head); font-weight: 600; }
form.filters { display: flex; gap: 12px; align-items: center; margin: 8px 0; flex-wrap: wrap; }
form.filters select, form.filters button { font: inherit; padding: 2px 6px; }
td.detail { color: var(--muted); font-size: 13px; max-width: 520px; }
#games-table td { white-space: nowrap; }
#games-table td:last-child { white-space: normal; }
tr.status-failed td { color: #b3261e; }
tr.status-queued td { color: var(--muted); }
.empty { color: var(--muted); font-style: italic; }
)css";

constexpr std::string_view kScript =
    R"js(// dca-master serve: keeps a page up to date without reloading it. The server renders every
// section of the page; this script asks for them again every few seconds (the body's data-live
// URL) and swaps those whose HTML changed, so scrolling and unchanged parts stay as they are.
(function () {
  'use strict';
  var body = document.body;
  var url = body.getAttribute('data-live');
  var interval = Number(body.getAttribute('data-interval')) || 2000;
  var shown = {};
  var timer = null;

  function pad(n) { return n < 10 ? '0' + n : String(n); }
  function ago(seconds) {
    var s = Math.max(0, Math.floor(seconds));
    if (s < 60) return s + 's ago';
    var m = Math.floor(s / 60);
    if (m < 60) return m + 'm ' + pad(s % 60) + 's ago';
    var h = Math.floor(m / 60);
    if (h < 48) return h + 'h ' + pad(m % 60) + 'm ago';
    return Math.floor(h / 24) + 'd ' + pad(h % 24) + 'h ago';
  }
  function tick() {
    var now = Date.now();
    var times = document.querySelectorAll('time.ago');
    for (var i = 0; i < times.length; ++i) {
      var at = Date.parse(times[i].getAttribute('datetime'));
      if (!isNaN(at)) times[i].textContent = ago((now - at) / 1000);
    }
  }
  function indicate(text, state) {
    var live = document.getElementById('live');
    if (live) { live.textContent = text; live.className = 'live ' + state; }
  }
  function schedule() {
    clearTimeout(timer);
    timer = setTimeout(refresh, interval);
  }
  function refresh() {
    if (document.hidden) { schedule(); return; }
    fetch(url, {cache: 'no-cache', headers: {'Accept': 'application/json'}})
      .then(function (response) {
        if (!response.ok) throw new Error('HTTP ' + response.status);
        return response.json();
      })
      .then(function (update) {
        Object.keys(update.sections).forEach(function (id) {
          var html = update.sections[id];
          var element = document.getElementById(id);
          if (shown[id] === html || !element) return;
          element.outerHTML = html;
          shown[id] = html;
        });
        if (update.title) document.title = update.title;
        body.setAttribute('data-refreshes', String(Number(body.getAttribute('data-refreshes') || 0) + 1));
        indicate('live', 'on');
        tick();
      })
      .catch(function (error) { indicate('offline: ' + error.message + ', retrying', 'off'); })
      .then(schedule);
  }
  tick();
  setInterval(tick, 1000);
  if (url) {
    document.addEventListener('visibilitychange', function () { if (!document.hidden) refresh(); });
    schedule();
  }
})();
)js";

}  // namespace

const std::string& StyleSheet() {
  static const std::string kSheet =
      std::string(report::StyleSheet()) + std::string(kDashboardStyle);
  return kSheet;
}

std::string_view Script() {
  return kScript;
}

}  // namespace dca::serve
