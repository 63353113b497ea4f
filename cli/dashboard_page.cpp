#include "cli/dashboard_page.hpp"

namespace galimo::cli {

std::string_view DashboardPage() {
  static constexpr std::string_view kPage = R"page(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>galimo dashboard</title>
<style>
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.2em 2em; color: #222; }
h1 { font-size: 1.4em; margin: 0 0 .2em; } h2 { font-size: 1.1em; margin: 1.2em 0 .4em; }
table { border-collapse: collapse; width: 100%; }
th, td { text-align: left; padding: .3em .6em; border-bottom: 1px solid #ddd; vertical-align: middle; }
th { background: #f4f4f4; font-weight: 600; }
tr.selected { background: #eef5ff; } tr[data-job] { cursor: pointer; }
.bar { position: relative; width: 12em; height: 1.1em; background: #e8e8e8; border-radius: 3px; }
.bar > span { position: absolute; left: 0; top: 0; bottom: 0; background: #0072B2; border-radius: 3px; }
.bar > em { position: absolute; left: .4em; top: -.05em; font-style: normal; font-size: .85em; color: #000; }
#stale { display: none; background: #fff3cd; border: 1px solid #e0c060; padding: .4em .8em; margin: .5em 0; }
#chart svg { width: 640px; max-width: 100%; height: auto; } #chart { min-height: 8em; }
.muted { color: #777; } .quarantined { color: #b00020; } #errors:empty { display: none; }
#errors { color: #b00020; white-space: pre-wrap; }
</style>
</head>
<body>
<h1>galimo</h1>
<div class="muted">updated <span id="updated">never</span></div>
<div id="stale"></div>
<pre id="errors"></pre>
<h2>Jobs</h2>
<table id="jobs"><thead><tr><th>job</th><th>name</th><th>state</th><th>generation</th>
<th>tasks of this step</th><th>ETA</th><th>best fitness</th><th>message</th></tr></thead><tbody></tbody></table>
<h2>Convergence <span id="chart-job" class="muted"></span></h2>
<div id="chart" class="muted">no generation finished yet</div>
<h2>Workers</h2>
<table id="workers"><thead><tr><th>worker</th><th>state</th><th>task in hand</th><th>progress</th>
<th>evaluations done</th><th>quarantine</th></tr></thead><tbody></tbody></table>
<script>
"use strict";
const errors = document.getElementById("errors");
function report(text) { errors.textContent += text + "\n"; }
window.addEventListener("error", e => report("error: " + e.message));
window.addEventListener("unhandledrejection", e => report("error: " + e.reason));
const consoleError = console.error.bind(console);
console.error = (...args) => { report("console.error: " + args.join(" ")); consoleError(...args); };

let selected = null, shownChart = "";
const firstSeen = {};  // job -> {generation -> seconds from its commit to this page showing it}

function cell(row, text, cls) {
  const td = row.insertCell(); td.textContent = text; if (cls) td.className = cls; return td;
}
function bar(row, done, total, label) {
  const td = row.insertCell(), outer = document.createElement("div"), fill = document.createElement("span");
  const text = document.createElement("em");
  outer.className = "bar"; fill.style.width = (total > 0 ? 100 * done / total : 0) + "%";
  text.textContent = label; outer.append(fill, text); td.append(outer);
}
function duration(s) {
  if (s === null || s === undefined) return "-";
  s = Math.round(s); const h = Math.floor(s / 3600), m = Math.floor(s % 3600 / 60);
  return h ? h + " h " + m + " min" : m ? m + " min " + (s % 60) + " s" : s + " s";
}
function number(v) { return v === null || v === undefined ? "-" : Number(v).toPrecision(6); }

function drawJobs(jobs, now) {
  const body = document.querySelector("#jobs tbody"); body.replaceChildren();
  for (const job of jobs) {
    const row = body.insertRow(); row.dataset.job = job.job;
    if (String(job.job) === selected) row.className = "selected";
    row.onclick = () => { selected = String(job.job); shownChart = ""; poll(); };
    const seen = firstSeen[job.job] = firstSeen[job.job] || {};
    for (const h of job.history) {
      if (!(h.generation in seen) && h.finished_unix_s) seen[h.generation] = now - h.finished_unix_s;
    }
    const last = job.history.length ? job.history[job.history.length - 1].generation : null;
    if (last !== null && last in seen) row.dataset.shownAfterS = seen[last].toFixed(3);
    cell(row, job.job); cell(row, job.name); cell(row, job.state);
    bar(row, job.generation, job.generations, job.generation + " of " + job.generations);
    row.cells[3].id = "generation-" + job.job; row.cells[3].dataset.value = job.generation;
    row.cells[3].title = "completed generations";
    const t = job.tasks, total = t.done + t.running + t.queued;
    bar(row, t.done, total, t.done + " / " + total + (t.running ? " (" + t.running + " running)" : ""));
    cell(row, job.state === "running" ? duration(job.eta_s) : "-");
    cell(row, number(job.best_fitness)); cell(row, job.message || "", "muted");
  }
}

function drawWorkers(workers) {
  const body = document.querySelector("#workers tbody"); body.replaceChildren();
  for (const w of workers) {
    const row = body.insertRow(); row.dataset.worker = w.id;
    cell(row, w.id); cell(row, w.state, w.state === "quarantined" ? "quarantined" : "");
    const held = (w.task_details || []).map(t => "job " + t.job + ", " + t.sequence + ", " +
                                             (t.generation < 0 ? "final" : "generation " + t.generation));
    cell(row, held.length ? held.join("; ") : w.tasks.length ? "task " + w.tasks.join(", ") : "-");
    if (w.tasks.length) bar(row, w.progress, 1, Math.round(100 * w.progress) + " %"); else cell(row, "-");
    cell(row, w.tasks_done);
    cell(row, w.quarantine_reason ? w.quarantine_reason + " (" + duration(w.quarantine_left_s) + " left)" : "-",
         w.quarantine_reason ? "quarantined" : "");
  }
}

async function drawChart(jobs) {
  if (!jobs.length) return;
  if (selected === null || !jobs.some(j => String(j.job) === selected)) {
    const running = jobs.filter(j => j.state === "running");
    selected = String((running.length ? running[running.length - 1] : jobs[jobs.length - 1]).job);
  }
  const job = jobs.find(j => String(j.job) === selected);
  document.getElementById("chart-job").textContent = "job " + job.job + " (" + job.name + ")";
  if (!job.history.length || job.chart === shownChart) return;
  const res = await fetch(job.chart, {cache: "no-store"});
  if (!res.ok) return;
  const chart = document.getElementById("chart");
  chart.innerHTML = await res.text(); chart.className = ""; chart.dataset.points = job.history.length;
  shownChart = job.chart;
}

async function poll() {
  let state;
  try {
    const res = await fetch("/api/state", {cache: "no-store"});
    state = await res.json();
  } catch (e) {
    const stale = document.getElementById("stale");
    stale.style.display = "block"; stale.textContent = "the dashboard does not answer: " + e;
    return;
  }
  const now = Date.now() / 1000;
  const stale = document.getElementById("stale");
  stale.style.display = state.error ? "block" : "none"; stale.textContent = state.error || "";
  document.getElementById("updated").textContent = new Date(state.updated_unix_s * 1000).toLocaleTimeString();
  drawJobs(state.jobs, now); drawWorkers(state.workers); await drawChart(state.jobs);
}

poll(); setInterval(poll, 1000);
</script>
</body>
</html>
)page";
  return kPage;
}

}  // namespace galimo::cli
