// RoboFish fish designer: the page's logic. Field checks here use the ranges the server
// sends (/api/spec); the server checks again with the CLI's rules (/api/validate).
"use strict";
const state = { spec: null, runId: null, timer: null, outlineTimer: null };
const $ = (id) => document.getElementById(id);

async function api(path, body) {
  const response = await fetch(path, body === undefined ? {} :
    { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  const type = response.headers.get("content-type") || "";
  const data = type.includes("json") ? await response.json() : await response.text();
  if (!response.ok) throw Object.assign(new Error("request failed"), { data });
  return data;
}

function values() {
  const out = {};
  for (const c of state.spec.controls) out[c.id] = $("in-" + c.id).value;
  return out;
}

function localError(c, text) {
  if (text.trim() === "" || !isFinite(Number(text))) return `'${text}' is not a number`;
  const v = Number(text);
  if (c.low !== null && (c.low_open ? v <= c.low : v < c.low)) return `must be ${c.low_open ? ">" : ">="} ${c.low} ${c.unit}`;
  if (c.high !== null && (c.high_open ? v >= c.high : v > c.high)) return `must be ${c.high_open ? "<" : "<="} ${c.high} ${c.unit}`;
  return "";
}

function showErrors(errors) {
  for (const c of state.spec.controls) {
    const message = errors[c.id] || "";
    $("error-" + c.id).textContent = message;
    $("error-" + c.id).hidden = !message;
    $("in-" + c.id).classList.toggle("bad", !!message);
  }
  $("run").disabled = Object.keys(errors).length > 0 || state.runId !== null;
}

function buildControls() {
  const box = $("controls");
  let group = null;
  for (const c of state.spec.controls) {
    if (c.group !== group) {
      group = c.group;
      box.insertAdjacentHTML("beforeend", `<h3>${group}</h3>`);
    }
    box.insertAdjacentHTML("beforeend",
      `<div class="row"><label for="in-${c.id}">${c.label}</label>` +
      `<input id="in-${c.id}" type="text" inputmode="decimal" value="${c.default}">` +
      `<span class="unit">${c.unit}</span><div class="error" id="error-${c.id}" hidden></div></div>`);
  }
  for (const c of state.spec.controls) $("in-" + c.id).addEventListener("input", changed);
  for (const [name, p] of Object.entries(state.spec.presets))
    $("preset").insertAdjacentHTML("beforeend", `<option value="${name}">${p.label}</option>`);
  for (const name of state.spec.scenarios)
    $("scenario").insertAdjacentHTML("beforeend", `<option value="${name}">${name}</option>`);
  $("scenario").value = state.spec.scenarios.includes("forward") ? "forward" : state.spec.scenarios[0];
}

function applyValues(v) {
  for (const [id, value] of Object.entries(v)) if ($("in-" + id)) $("in-" + id).value = value;
  changed();
}

function applyPreset() {
  const p = state.spec.presets[$("preset").value];
  const defaults = {};
  for (const c of state.spec.controls) defaults[c.id] = c.default;
  $("preset-source").textContent = "Source: " + p.source;
  applyValues({ ...defaults, ...p.values });
}

function changed() {
  const errors = {};
  for (const c of state.spec.controls) {
    const e = localError(c, $("in-" + c.id).value);
    if (e) errors[c.id] = e;
  }
  showErrors(errors);
  if (Object.keys(errors).length) return;
  clearTimeout(state.outlineTimer);
  state.outlineTimer = setTimeout(refreshOutline, 120);
}

async function refreshOutline() {
  const answer = await api("/api/outline", { values: values(), scenario: $("scenario").value });
  showErrors(answer.errors);
  if (answer.outline) drawOutline(answer.outline);
}

function path(xs, ys, map, close) {
  return xs.map((x, i) => `${i ? "L" : "M"}${map(x, ys[i]).join(",")}`).join("") + (close ? "Z" : "");
}

function drawOutline(o) {
  const front = o.semi_length;                           // body x of the snout [m]
  const scale = 600 / o.total_length;
  const map = (x, y) => [(20 + (front - x) * scale).toFixed(2), (100 + y * scale).toFixed(2)];
  $("hull-top").setAttribute("d", path(o.hull_top[0], o.hull_top[1], map, true));
  $("gill-top").setAttribute("d", path(o.gill[0], o.gill[1], map, false));
  $("tail-top").setAttribute("d", path(o.tail_top[0], o.tail_top[1], map, true));
  $("hull-side").setAttribute("d", path(o.hull_side[0], o.hull_side[1], map, true));
  $("fin-side").setAttribute("d", path(o.fin_side[0], o.fin_side[1], map, true));
  $("tail-side").setAttribute("d", path(o.chain[0], o.chain[0].map(() => 0), map, false));
  for (const view of ["top", "side"]) {
    const g = $("servos-" + view);
    g.innerHTML = "";
    o.servos.forEach((x, i) => {
      const [px] = map(x, 0);
      g.insertAdjacentHTML("beforeend", `<line class="servo" x1="${px}" x2="${px}" y1="20" y2="180"/>` +
        `<circle class="servo-dot" cx="${px}" cy="100" r="3"/><text x="${px}" y="16" font-size="10" text-anchor="middle">S${i + 1}</text>`);
    });
  }
  $("dimensions").textContent = `total length ${(o.total_length * 1000).toFixed(0)} mm; ` +
    `servos (dashed) at the tail joints, ${o.servos.length} of them; snout on the left`;
}

async function run() {
  $("status").textContent = "starting ...";
  $("progress").style.width = "0";
  try {
    const answer = await api("/api/runs", { values: values(), scenario: $("scenario").value });
    state.runId = answer.id;
  } catch (error) {
    const detail = error.data && error.data.detail;
    if (detail && detail.errors) showErrors(detail.errors);
    $("status").textContent = "not started: " + JSON.stringify(detail);
    return;
  }
  $("run").disabled = true;
  $("cancel").disabled = false;
  state.timer = setInterval(poll, 300);
}

async function poll() {
  const s = await api(`/api/runs/${state.runId}`);
  $("progress").style.width = (100 * (s.progress || 0)).toFixed(1) + "%";
  if (s.status === "running") { $("status").textContent = `running ... ${(100 * s.progress).toFixed(0)} %`; return; }
  clearInterval(state.timer);
  const id = state.runId;
  state.runId = null;
  $("cancel").disabled = true;
  changed();
  if (s.status === "cancelled") { $("status").textContent = "cancelled"; return; }
  if (s.status !== "ok") { $("status").textContent = `run ${s.status}: ${s.error}`; }
  else $("status").textContent = "done";
  showMetrics(s.metrics || {});
  showFiles(id, s.files || []);
  if (s.status === "ok") await showAnimation(id);
}

function showMetrics(metrics) {
  const rows = Object.entries(metrics).map(([k, v]) =>
    `<tr><td>${k}</td><td>${Array.isArray(v) ? v.map((x) => Number(x).toFixed(3)).join(", ") :
      (typeof v === "number" ? v.toPrecision(4) : v)}</td></tr>`);
  $("metrics").innerHTML = rows.join("");
}

function showFiles(id, files) {
  const base = `/api/runs/${id}/files/`;
  $("downloads").innerHTML = ["results.csv", "summary.json", "report.html"].filter((f) => files.includes(f))
    .map((f) => `<a href="${base}${f}" download="${f}">${f}</a>`).join("");
  $("figures").innerHTML = files.filter((f) => f.endsWith(".png"))
    .map((f) => `<img src="${base}${f}" alt="${f}" title="${f}">`).join("");
}

async function showAnimation(id) {
  const a = await api(`/api/runs/${id}/animation`);
  const parts = [["hull_top", "#f5a03c", 4], ["hull_side", "#784614", 2], ["tail", "#c82828", 6], ["fin", "#780000", 4]];
  const first = a.frames[0];
  const trace = (f, [name, color, width]) => ({ type: "scatter3d", mode: name === "tail" ? "lines+markers" : "lines",
    x: f[name][0], y: f[name][1], z: f[name][2], name, line: { color, width }, marker: { size: 3, color: "#17486b" } });
  const data = [{ type: "scatter3d", mode: "lines", name: "track", x: a.track[0], y: a.track[1], z: a.track[2],
                  line: { color: "#4682c8", width: 2 } }, ...parts.map((p) => trace(first, p))];
  // the camera follows the fish: each frame's axes span a cube of 2 R around its hull
  const mean = (v) => v.reduce((s, x) => s + x, 0) / v.length;
  const hull = a.frames[0].hull_top;
  const R = 0.8 * Math.hypot(Math.max(...hull[0]) - Math.min(...hull[0]), Math.max(...hull[1]) - Math.min(...hull[1])) + 0.1;
  const view = (f) => {
    const c = [0, 1, 2].map((k) => mean(f.hull_top[k]));
    return { scene: { xaxis: { range: [c[0] - R, c[0] + R] }, yaxis: { range: [c[1] - R, c[1] + R] },
                      zaxis: { range: [c[2] - R, c[2] + R] } } };
  };
  const frames = a.frames.map((f, i) => ({ name: String(i), data: parts.map((p) => trace(f, p)), traces: [1, 2, 3, 4],
                                           layout: view(f) }));
  const steps = a.frames.map((f, i) => ({ method: "animate", label: f.t.toFixed(1),
    args: [[String(i)], { mode: "immediate", frame: { duration: 0, redraw: true }, transition: { duration: 0 } }] }));
  const layout = {
    margin: { l: 0, r: 0, t: 10, b: 0 }, showlegend: false,
    scene: { aspectmode: "cube", xaxis: { title: { text: "east [m]" }, ...view(first).scene.xaxis },
             yaxis: { title: { text: "north [m]" }, ...view(first).scene.yaxis },
             zaxis: { title: { text: "up [m]" }, ...view(first).scene.zaxis } },
    updatemenus: [{ type: "buttons", x: 0.05, y: 0.05, direction: "left", buttons: [
      { label: "Play", method: "animate", args: [null, { frame: { duration: 1000 / a.fps, redraw: true }, fromcurrent: true, transition: { duration: 0 } }] },
      { label: "Pause", method: "animate", args: [[null], { mode: "immediate", frame: { duration: 0, redraw: false } }] }] }],
    sliders: [{ x: 0.15, len: 0.8, y: 0.05, currentvalue: { prefix: "t = ", suffix: " s" }, steps }],
  };
  await Plotly.newPlot("animation", data, layout, { responsive: true, displayModeBar: false });
  await Plotly.addFrames("animation", frames);
}

async function save() {
  try {
    const text = await api("/api/scenario", { values: values(), scenario: $("scenario").value });
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([text], { type: "text/csv" }));
    link.download = `design_${$("scenario").value}.csv`;
    link.click();
  } catch (error) { $("status").textContent = "cannot save: " + JSON.stringify(error.data); }
}

async function load(event) {
  const file = event.target.files[0];
  if (!file) return;
  try {
    const answer = await api("/api/load", { text: await file.text() });
    applyValues(answer.values);
    $("status").textContent = `loaded ${file.name}`;
  } catch (error) { $("status").textContent = `cannot load ${file.name}: ${error.data && error.data.detail}`; }
  event.target.value = "";
}

async function main() {
  state.spec = await api("/api/spec");
  buildControls();
  $("preset").addEventListener("change", applyPreset);
  $("run").addEventListener("click", run);
  $("cancel").addEventListener("click", () => api(`/api/runs/${state.runId}/cancel`, {}));
  $("save").addEventListener("click", save);
  $("load").addEventListener("change", load);
  applyPreset();
}
main();
