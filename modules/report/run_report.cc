// RenderRunReport and WriteRunReport (run_report.h): the page's head and
// styles, the header with the TCP and the verdict, and the sections of
// report_sections.h in the order an engineer reads them.
#include "modules/report/run_report.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "modules/core/errors.h"
#include "modules/core/output_file.h"
#include "modules/report/html.h"
#include "modules/report/report_sections.h"

namespace retrotrack {

namespace {

using report::Escape;
using report::Fixed;
using report::kMmDecimals;
using report::Triple;

// No web fonts: the faces every Debian desktop and headless Chromium have.
constexpr char kStyle[] = R"CSS(
:root { --ink: #1b2430; --muted: #5b6775; --rule: #d5dbe2; --band: #1f2d3d;
        --ok: #1e7b4a; --warn: #b7791f; --bad: #b42318; --head: #eef1f5; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #fff; font: 13px/1.45 "DejaVu Sans",
       "Helvetica Neue", Arial, sans-serif; }
header.top { background: var(--band); color: #fff; padding: 18px 32px 16px; }
header.top .kicker { font-size: 11px; letter-spacing: .12em; text-transform: uppercase;
                     color: #aebccc; }
header.top h1 { font-size: 19px; font-weight: normal; margin: 4px 0 10px; }
header.top h1 b { font-weight: bold; }
.tcpline { display: flex; flex-wrap: wrap; align-items: baseline; gap: 6px 16px; }
.tcp { font-size: 30px; font-weight: bold; font-variant-numeric: tabular-nums;
       letter-spacing: -.01em; }
.pm { font-size: 20px; color: #dbe4ee; font-variant-numeric: tabular-nums; }
.badge { align-self: center; padding: 4px 12px; border-radius: 4px; font-weight: bold;
         font-size: 13px; letter-spacing: .08em; color: #fff; }
.badge.ok { background: var(--ok); } .badge.warn { background: var(--warn); }
.badge.bad { background: var(--bad); }
header.top .meta { margin-top: 8px; color: #c8d3df; }
header.top .meta b { color: #fff; }
nav { padding: 8px 32px; border-bottom: 1px solid var(--rule); background: #f7f9fb;
      font-size: 12px; }
nav a { color: #1f5fa8; text-decoration: none; margin-right: 14px; }
main { padding: 4px 32px 40px; max-width: 1150px; }
.verdict { margin: 16px 0 4px; padding: 10px 14px; border-left: 5px solid var(--ok);
           background: #f1f8f4; }
.verdict.warn { border-color: var(--warn); background: #fdf7ec; }
.verdict.bad { border-color: var(--bad); background: #fcf0ef; }
.verdict ul { margin: 6px 0 0; padding-left: 20px; }
h2 { font-size: 17px; margin: 30px 0 8px; padding-bottom: 3px;
     border-bottom: 2px solid var(--band); }
h3 { font-size: 14px; margin: 18px 0 6px; }
p { margin: 6px 0; }
p.note, figcaption, .desc { color: var(--muted); }
.desc { font-size: 11px; font-weight: normal; }
table { border-collapse: collapse; margin: 6px 0 10px; font-variant-numeric: tabular-nums; }
th, td { padding: 3px 9px; border-bottom: 1px solid var(--rule); vertical-align: top; }
th { background: var(--head); text-align: left; font-weight: bold; font-size: 12px;
     white-space: nowrap; }
th.grp { text-align: center; border-left: 2px solid #fff; }
td.n { text-align: right; white-space: nowrap;
       font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 12px; }
tr.recrow td { background: #e8f3ec; }
table.methods { width: 100%; }
table.methods td:first-child { max-width: 250px; }
.sig { color: var(--muted); font-size: 11px; }
tr.agg td { background: #f7f9fb; color: var(--muted); }
tr.all td { border-top: 2px solid var(--ink); font-weight: bold; }
tr.rej td { color: var(--bad); }
table.kv td:first-child { color: var(--muted); white-space: nowrap; }
td[colspan] { white-space: nowrap; }
table.compact td { padding: 2px 8px; }
.recbadge { display: inline-block; background: var(--ok); color: #fff; border-radius: 3px;
       font-size: 10px; padding: 0 5px; letter-spacing: .05em; vertical-align: 1px; }
.text-good { color: var(--ok); font-weight: bold; }
.text-bad { color: var(--bad); font-weight: bold; }
ul.warnings li { color: #7a4d0b; } ul.failed li { color: var(--bad); }
code { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 12px;
       overflow-wrap: anywhere; }
figure { margin: 8px 0 14px; break-inside: avoid; }
svg { display: block; max-width: 100%; height: auto; }
svg text { font-family: "DejaVu Sans", Arial, sans-serif; fill: var(--ink); }
svg text.tk { font-size: 10px; fill: var(--muted); }
svg text.lb { font-size: 11px; }
svg text.ax { font-size: 12px; font-style: italic; }
svg text.vt { font-size: 13px; font-weight: bold; }
details summary { cursor: pointer; color: #1f5fa8; margin: 6px 0; }
footer { margin-top: 30px; color: var(--muted); font-size: 11px; }
@media print { header.top, .badge, tr.recrow td { -webkit-print-color-adjust: exact;
               print-color-adjust: exact; } nav { display: none; } }
)CSS";

struct Verdict {
  std::string css;  // ok, warn, bad
  std::string text;
};

Verdict VerdictOf(const RunReportInput& input) {
  const TcpCalibration* c = input.tcp;
  if (c == nullptr) return {"bad", "NO TCP"};
  if (!c->reliable) return {"bad", "UNRELIABLE"};
  if (!c->warnings.empty()) {
    return {"warn", "RELIABLE, " + std::to_string(c->warnings.size()) +
                        (c->warnings.size() == 1 ? " WARNING" : " WARNINGS")};
  }
  return {"ok", "RELIABLE"};
}

const TcpErrorRow* RecommendedError(const TcpCalibration& c) {
  for (const TcpErrorRow& row : c.errors) {
    if (row.group == "all" && row.method == c.method) return &row;
  }
  return nullptr;
}

std::string Header(const RunReportInput& input, const Verdict& verdict) {
  const TcpCalibration* c = input.tcp;
  std::string html =
      "<header class=\"top\">\n<div class=\"kicker\">retrotrack run report";
  if (!input.run.dataset.empty()) html += " \xC2\xB7 " + Escape(input.run.dataset);
  html += "</div>\n";
  if (c == nullptr) {
    html +=
        "<h1>Tool centre point: not determined</h1>\n<div class=\"tcpline\">"
        "<span id=\"tcp\" class=\"tcp\">TCP not determined</span>"
        "<span class=\"badge " +
        verdict.css + "\">" + verdict.text + "</span></div>\n";
    html += "</header>\n";
    return html;
  }
  html +=
      "<h1>Tool centre point of <b>" + Escape(c->tool) + "</b>" +
      (c->reference.empty() ? std::string(" (pivot, no reference)")
                            : " on the sphere of <b>" + Escape(c->reference) + "</b>") +
      ", in the tool's frame</h1>\n";
  html += "<div class=\"tcpline\"><span id=\"tcp\" class=\"tcp\">TCP " +
          Triple(c->tcp_mm, kMmDecimals) + " mm</span>";
  if (c->sigma_mm) {
    html += "<span class=\"pm\" id=\"tcp-sigma\">\xC2\xB1 " +
            Triple(*c->sigma_mm, kMmDecimals) + " mm (1\xCF\x83)</span>";
  } else {
    html += "<span class=\"pm\" id=\"tcp-sigma\">no 1\xCF\x83 from method " +
            Escape(c->method) + "</span>";
  }
  html += "<span class=\"badge " + verdict.css + "\" id=\"verdict\">" + verdict.text +
          "</span></div>\n";
  html += "<div class=\"meta\">method <b>" + Escape(c->method) +
          "</b> \xC2\xB7 contact radius " + Fixed(c->radius_mm, kMmDecimals) +
          " mm \xC2\xB7 " + report::Count(c->num_usable_frames) + " of " +
          report::Count(c->num_frames_in_log) + " frames usable";
  if (c->pivot_world_mm) {
    html +=
        " \xC2\xB7 pivot (world) " + Triple(*c->pivot_world_mm, kMmDecimals) + " mm";
  }
  if (c->expected_tcp_mm) {
    html += " \xC2\xB7 expected " + Triple(*c->expected_tcp_mm, kMmDecimals) + " mm";
    if (const TcpErrorRow* e = RecommendedError(*c)) {
      html += ", error |e| <b>" + Fixed(e->norm_mm, kMmDecimals) + " mm</b>";
    }
  }
  html += "</div>\n</header>\n";
  return html;
}

std::string VerdictBox(const RunReportInput& input, const Verdict& verdict) {
  const TcpCalibration* c = input.tcp;
  std::string html = "<div class=\"verdict " + verdict.css + "\">";
  if (c == nullptr) {
    html += "<b>The TCP could not be determined:</b> " +
            Escape(input.tcp_error.empty() ? std::string("no reason given")
                                           : input.tcp_error);
    return html + "</div>\n";
  }
  if (!c->reliable) {
    html += "<b>The result is flagged unreliable</b>; see the warnings.";
  } else if (!c->warnings.empty()) {
    html += "<b>The result passed the reliability checks, with warnings.</b>";
  } else {
    html +=
        "<b>The result passed the reliability checks</b> (coverage of the contact "
        "directions, conditioning, outlier tests) without warnings.";
  }
  // The sphere's decision, unless it is among the warnings already.
  if (c->sphere && !c->sphere->decision.empty() &&
      std::find(c->warnings.begin(), c->warnings.end(), c->sphere->decision) ==
          c->warnings.end()) {
    html += " Reference sphere: " + Escape(c->sphere->decision) + ".";
  }
  if (!c->warnings.empty()) {
    html += "\n<ul>\n";
    for (const std::string& w : c->warnings) html += "<li>" + Escape(w) + "</li>\n";
    html += "</ul>";
  }
  return html + "</div>\n";
}

// The id and the heading of a section made by RenderRunReport.
std::string SectionId(const std::string& html) {
  const size_t start = html.find("id=\"");
  if (start == std::string::npos) return "";
  const size_t end = html.find('"', start + 4);
  return html.substr(start + 4, end - start - 4);
}

std::string SectionTitle(const std::string& html) {
  const size_t start = html.find("<h2>");
  const size_t end = html.find("</h2>");
  if (start == std::string::npos || end == std::string::npos) return "";
  return html.substr(start + 4, end - start - 4);  // already escaped
}

}  // namespace

std::string RenderRunReport(const RunReportInput& input) {
  const Verdict verdict = VerdictOf(input);
  std::vector<std::string> sections;
  if (const TcpCalibration* c = input.tcp) {
    sections.push_back(report::MethodsSection(*c));
    sections.push_back(report::GroupTableSection(*c));
    sections.push_back(report::SphereCheckSection(*c));
    sections.push_back(report::ContactFigureSection(*c, input.direction_tag));
    sections.push_back(report::ResidualsSection(*c));
    sections.push_back(report::RejectedFramesSection(*c));
    sections.push_back(report::ContactDetailsSection(*c));
  }
  if (input.timeline != nullptr)
    sections.push_back(report::TimelineSection(*input.timeline));
  sections.push_back(report::CamerasSection(input.cameras));
  if (input.calibrated_network != nullptr) {
    sections.push_back(
        report::NetworkSection(*input.calibrated_network, input.run.network));
  }
  RunFacts facts = input.run;
  if (!facts.expected_tcp_mm && input.tcp != nullptr) {
    facts.expected_tcp_mm = input.tcp->expected_tcp_mm;
  }
  sections.push_back(report::RunFactsSection(facts));

  std::string title = "retrotrack run report";
  if (input.tcp != nullptr) title += ": TCP of " + input.tcp->tool;
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "style-src 'unsafe-inline'\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta name=\"generator\" content=\"retrotrack\">\n<title>" +
      Escape(title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  html += Header(input, verdict);
  html += "<nav>";
  for (const std::string& s : sections) {
    if (s.empty()) continue;
    html += "<a href=\"#" + SectionId(s) + "\">" + SectionTitle(s) + "</a>";
  }
  html += "</nav>\n<main>\n";
  html += VerdictBox(input, verdict);
  for (const std::string& s : sections) html += s;
  html += "<footer>Made by retrotrack";
  if (!input.run.start_time.empty())
    html += " for the run started " + Escape(input.run.start_time);
  html +=
      ". Lengths in mm, angles in degrees; 1\xCF\x83 are standard "
      "deviations.</footer>\n";
  html += "</main>\n</body>\n</html>\n";
  return html;
}

void WriteRunReport(const std::string& path, const RunReportInput& input) {
  WriteFileAtomically(path, RenderRunReport(input));
}

}  // namespace retrotrack
