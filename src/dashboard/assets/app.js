// The hdf3d fleet dashboard: the fleet table, one bird's-eye view per camera and the settings
// panel, fed by the server's /events stream (a snapshot of every camera, at most 5 a second).
"use strict";

const tbody = document.querySelector("#fleet tbody");
const views = document.getElementById("views");
const link = document.getElementById("link");
let selected = null; // "robot/camera" whose settings are open

const fmt = (v, digits, unit) => (v === null || v === undefined ? "–" : v.toFixed(digits) + (unit || ""));

function cell(text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  return td;
}

// Rows are kept and updated in place (a row's settings button stays the same element while
// snapshots arrive), added and removed as cameras come and go.
function renderTable(cameras) {
  document.getElementById("empty").hidden = cameras.length > 0;
  const keep = new Set();
  cameras.forEach((c, i) => {
    const id = c.robot + "/" + c.camera;
    keep.add(id);
    let tr = tbody.querySelector(`tr[data-camera="${CSS.escape(id)}"]`);
    if (!tr) {
      tr = document.createElement("tr");
      tr.dataset.camera = id;
      for (let k = 0; k < 9; k++) tr.append(cell(""));
      const td = document.createElement("td");
      const b = document.createElement("button");
      b.textContent = "settings";
      b.className = "open-settings";
      b.addEventListener("click", () => openSettings(c.robot, c.camera));
      td.append(b);
      tr.append(td);
    }
    if (tbody.children[i] !== tr) tbody.insertBefore(tr, tbody.children[i] || null);
    const s = c.status || {};
    const values = [
      [c.robot], [c.camera],
      [c.alive ? "yes" : "no", c.alive ? "alive" : "dead"],
      [fmt(s.fps, 1), "num"],
      [fmt(s.latency_p50_ms, 1, " ms"), "num"],
      [fmt(s.latency_p99_ms, 1, " ms"), "num"],
      [s.frames_dropped === undefined ? "–" : String(s.frames_dropped), "num"],
      [s.last_error || "", "err"],
      [s.model || ""],
    ];
    values.forEach(([text, cls], k) => {
      const td = tr.children[k];
      if (td.textContent !== text) td.textContent = text;
      td.className = cls || "";
    });
  });
  for (const tr of [...tbody.children]) if (!keep.has(tr.dataset.camera)) tr.remove();
}

function viewFor(id) {
  let v = views.querySelector(`[data-camera="${CSS.escape(id)}"]`);
  if (!v) {
    v = document.createElement("div");
    v.className = "view";
    v.dataset.camera = id;
    const h = document.createElement("h3");
    const name = document.createElement("span");
    name.textContent = id;
    const info = document.createElement("span");
    info.className = "muted info";
    h.append(name, info);
    const canvas = document.createElement("canvas");
    canvas.width = 360;
    canvas.height = 300;
    v.append(h, canvas);
    views.append(v);
  }
  return v;
}

// Camera-frame X (right) and Z (forward) in metres onto the canvas: the camera at the bottom
// centre, Z up the canvas.
function drawView(c) {
  const v = viewFor(c.robot + "/" + c.camera);
  const canvas = v.querySelector("canvas");
  const g = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height;
  let range = 8;
  for (const b of c.boxes) range = Math.max(range, b.z + Math.max(b.size_x, b.size_z));
  range = Math.min(Math.ceil(range / 2) * 2, 60);
  const scale = (H - 20) / range;
  const px = (x, z) => [W / 2 + x * scale, H - 10 - z * scale];
  g.fillStyle = "#10161c";
  g.fillRect(0, 0, W, H);
  g.strokeStyle = "#2a3540";
  g.lineWidth = 1;
  g.fillStyle = "#68727d";
  g.font = "10px sans-serif";
  for (let r = 2; r <= range; r += 2) {
    const [, y] = px(0, r);
    g.beginPath();
    g.moveTo(0, y);
    g.lineTo(W, y);
    g.stroke();
    g.fillText(r + " m", 4, y - 2);
  }
  const [cx, cy] = px(0, 0);
  g.fillStyle = "#ffffff";
  g.beginPath();
  g.moveTo(cx, cy - 8);
  g.lineTo(cx - 6, cy + 4);
  g.lineTo(cx + 6, cy + 4);
  g.fill();
  let drawn = 0;
  for (const b of c.boxes) {
    const [x, y] = px(b.x, b.z);
    g.save();
    g.translate(x, y);
    // A yaw about the camera's Y axis (down) turns X towards Z: clockwise seen from above.
    g.rotate(-b.yaw);
    g.fillStyle = b.color;
    g.globalAlpha = 0.85;
    const w = Math.max(b.size_x * scale, 3), d = Math.max(b.size_z * scale, 3);
    g.fillRect(-w / 2, -d / 2, w, d);
    g.restore();
    g.globalAlpha = 1;
    g.fillStyle = "#ffffff";
    g.fillText(`${b.class} ${b.score.toFixed(2)}${b.track_id ? ` #${b.track_id}${b.confirmed ? "" : "?"}` : ""}`, x + 6, y - 6);
    drawn++;
  }
  canvas.dataset.boxes = String(drawn);
  v.querySelector(".info").textContent = `${drawn} boxes` + (c.seq === null || c.seq === undefined ? "" : `, frame ${c.seq}`);
}

function render(snapshot) {
  renderTable(snapshot.cameras);
  const ids = new Set(snapshot.cameras.map((c) => c.robot + "/" + c.camera));
  for (const v of [...views.children]) if (!ids.has(v.dataset.camera)) v.remove();
  for (const c of snapshot.cameras) drawView(c);
}

function connect() {
  const es = new EventSource("/events");
  es.addEventListener("open", () => { link.textContent = "live"; link.className = "link up"; });
  es.addEventListener("error", () => { link.textContent = "reconnecting"; link.className = "link down"; });
  es.addEventListener("fleet", (e) => render(JSON.parse(e.data)));
}

// --- settings -------------------------------------------------------------------------------

function show(id, text) {
  const el = document.getElementById(id);
  el.textContent = text || "";
  el.hidden = !text;
}

async function loadConfig() {
  const [robot, camera] = selected.split("/");
  const r = await fetch(`/api/config/${encodeURIComponent(robot)}/${encodeURIComponent(camera)}`);
  const body = await r.json();
  if (r.ok) document.getElementById("settings-config").textContent = JSON.stringify(body, null, 2);
  else show("settings-error", body.error);
}

function openSettings(robot, camera) {
  selected = robot + "/" + camera;
  document.getElementById("settings").hidden = false;
  document.getElementById("settings-camera").textContent = selected;
  document.getElementById("settings-config").textContent = "loading…";
  show("settings-error", "");
  show("settings-ok", "");
  loadConfig();
}

// `a.b.c=value` lines (value read as JSON where it parses, else as a string) into one object.
function parseChange(text) {
  const t = text.trim();
  if (t.startsWith("{")) return JSON.parse(t);
  const out = {};
  for (const line of t.split("\n").map((l) => l.trim()).filter((l) => l)) {
    const eq = line.indexOf("=");
    if (eq < 1) throw new Error(`"${line}": expected key=value`);
    const path = line.slice(0, eq).trim().split(".");
    const raw = line.slice(eq + 1).trim();
    let value;
    try { value = JSON.parse(raw); } catch { value = raw; }
    let o = out;
    for (const k of path.slice(0, -1)) o = o[k] = (typeof o[k] === "object" && o[k] !== null ? o[k] : {});
    o[path[path.length - 1]] = value;
  }
  return out;
}

document.getElementById("settings-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  show("settings-error", "");
  show("settings-ok", "");
  let change;
  try { change = parseChange(document.getElementById("settings-change").value); }
  catch (err) { show("settings-error", String(err.message || err)); return; }
  const [robot, camera] = selected.split("/");
  const r = await fetch(`/api/config/${encodeURIComponent(robot)}/${encodeURIComponent(camera)}`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(change),
  });
  const body = await r.json();
  if (r.ok) {
    show("settings-ok", "accepted");
    document.getElementById("settings-config").textContent = JSON.stringify(body, null, 2);
  } else {
    show("settings-error", "refused: " + body.error);
  }
});

document.getElementById("settings-close").addEventListener("click", () => {
  document.getElementById("settings").hidden = true;
  selected = null;
});

connect();
