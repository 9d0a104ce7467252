// SPDX-License-Identifier: MIT
// qimu view: the orientation stream as a 3D board. The server (qimu/view.py) sends its state as
// server-sent events on /events; each one is drawn at once. The quaternion q (w, x, y, z) maps
// the sensor frame to the earth frame (lib/include/qimu/conventions.h), which is exactly what
// three.js does with an object's quaternion: it maps the object's own axes into its parent's.
// So the board lives in the sensor frame and the scene is the earth frame.
//
// window.qimuView.drawn holds what was last drawn: the quaternion read back from the board's
// world matrix after rendering, with the state's update number and the frame's timestamp;
// window.qimuView.pause(true) holds the board still (the pause button) and returns it.
import * as THREE from "./vendor/three/three.module.min.js";

const EARTH_AXES = { ENU: ["E", "N", "U"], NED: ["N", "E", "D"], NWU: ["N", "W", "U"] };
const AXIS_COLOURS = [0xff5555, 0x55dd55, 0x5599ff];
const COUNTERS = [
  ["frames", "frames"], ["lost", "lost"], ["crc_errors", "CRC errors"],
  ["framing_errors", "framing errors"], ["oversize", "oversize"], ["too_short", "too short"],
  ["truncated", "truncated"], ["bad_version", "other version"], ["malformed", "malformed"],
  ["unknown_type", "unknown type"], ["reopened", "port reopened"], ["bytes", "bytes"],
];
const BAD = new Set(["lost", "crc_errors", "framing_errors", "oversize", "too_short",
  "truncated", "bad_version", "malformed", "unknown_type"]);

const view = { drawn: null, state: null, draws: 0, threeVersion: THREE.REVISION };
window.qimuView = view;

const canvas = document.getElementById("board");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0x15181d);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(38, 1, 0.1, 100);

scene.add(new THREE.HemisphereLight(0xffffff, 0x303840, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(3, -2, 6);
scene.add(sun);
// A light from the viewer too, so that a face turned to the camera is never in the dark.
const headlight = new THREE.DirectionalLight(0xffffff, 1.2);
headlight.position.set(0, 0, 1);
camera.add(headlight);
scene.add(camera);

// A text label facing the camera; onTop: drawn over everything (the board's own axes).
function label(text, colour, size, onTop) {
  const c = document.createElement("canvas");
  c.width = c.height = 64;
  const g = c.getContext("2d");
  g.font = "bold 44px sans-serif";
  g.textAlign = "center";
  g.textBaseline = "middle";
  g.fillStyle = colour;
  g.fillText(text, 32, 34);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c),
    depthTest: !onTop }));
  sprite.scale.set(size, size, 1);
  return sprite;
}

function axes(names, colours, length, headLength, labelSize, onTop) {
  const group = new THREE.Group();
  const dirs = [new THREE.Vector3(1, 0, 0), new THREE.Vector3(0, 1, 0), new THREE.Vector3(0, 0, 1)];
  dirs.forEach((d, i) => {
    const colour = colours[i];
    group.add(new THREE.ArrowHelper(d, new THREE.Vector3(), length, colour, headLength,
      headLength * 0.45));
    const tag = label(names[i], "#" + colour.toString(16).padStart(6, "0"), labelSize, onTop);
    tag.position.copy(d).multiplyScalar(length + labelSize * 0.6);
    group.add(tag);
  });
  return group;
}

// The board: a PCB in the sensor's x-y plane, z out of its top face, a chip on top near the
// origin and a connector on the +x edge, so that every rotation shows.
function makeBoard() {
  const board = new THREE.Group();
  const mat = (colour, roughness) => new THREE.MeshStandardMaterial({ color: colour, roughness,
    metalness: 0.1 });
  const pcb = new THREE.Mesh(new THREE.BoxGeometry(2.0, 1.2, 0.08), mat(0x1f7a3a, 0.6));
  board.add(pcb);
  const chip = new THREE.Mesh(new THREE.BoxGeometry(0.42, 0.42, 0.07), mat(0x1b1b1f, 0.4));
  chip.position.set(0, 0, 0.075);
  board.add(chip);
  const dot = new THREE.Mesh(new THREE.CylinderGeometry(0.03, 0.03, 0.02, 16), mat(0xdddddd, 0.3));
  dot.rotation.x = Math.PI / 2;
  dot.position.set(-0.14, 0.14, 0.115);
  board.add(dot);
  const connector = new THREE.Mesh(new THREE.BoxGeometry(0.22, 0.5, 0.16), mat(0xa8adb4, 0.35));
  connector.position.set(0.93, 0, 0.12);
  board.add(connector);
  const underside = new THREE.Mesh(new THREE.BoxGeometry(1.6, 0.8, 0.01), mat(0x14552a, 0.8));
  underside.position.set(0, 0, -0.045);
  board.add(underside);
  board.add(axes(["x", "y", "z"], AXIS_COLOURS, 1.55, 0.22, 0.3, true));
  return board;
}

const board = makeBoard();
scene.add(board);
const earth = new THREE.Group();
scene.add(earth);
let earthName = null;

// The earth frame: a grid in its horizontal plane below the board and its axes in grey.
// NED's z points down, so the camera's up is -z there.
function setEarth(name) {
  if (name === earthName) return;
  earthName = name;
  earth.clear();
  const down = name === "NED" ? 1 : -1;
  const grid = new THREE.GridHelper(6, 12, 0x4a525c, 0x2c323a);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(0, 0, 1.3 * down);
  earth.add(grid);
  const e = axes(EARTH_AXES[name], [0x9aa3ad, 0x9aa3ad, 0x9aa3ad], 0.8, 0.14, 0.26, false);
  e.position.set(-2.2, -0.8, 1.3 * down);
  earth.add(e);
  camera.up.set(0, 0, -down);
  camera.position.set(3.6, -4.4, -3.1 * down);
  camera.lookAt(0, 0, 0.15 * down);
  document.getElementById("earth-name").textContent = name;
}

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) ||
      canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

// Yaw, pitch, roll [deg] of (w, x, y, z), ZYX as in conventions.h: at pitch +-90 deg the whole
// combined angle goes into yaw and roll is 0 (the same rule as qimu.wire.euler_zyx_deg).
function eulerZyxDeg([w, x, y, z]) {
  const n = Math.hypot(w, x, y, z) || 1;
  w /= n; x /= n; y /= n; z /= n;
  const s = Math.max(-1, Math.min(1, 2 * (w * y - x * z)));
  const deg = 180 / Math.PI;
  if (Math.abs(s) >= 1 - 1e-12) {
    let yaw = -2 * Math.atan2(x, w) * (s > 0 ? 1 : -1);
    yaw = Math.atan2(Math.sin(yaw), Math.cos(yaw));
    return [yaw * deg, Math.asin(s) * deg, 0];
  }
  return [Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * deg, Math.asin(s) * deg,
    Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * deg];
}

const text = (id, value) => { document.getElementById(id).textContent = value; };
const signed = (v, digits) => (v >= 0 ? "+" : "") + v.toFixed(digits);

function showCounters(state) {
  const rows = COUNTERS.map(([key, name]) => {
    const v = state.counters[key];
    const bad = BAD.has(key) && v > 0 ? " class=\"bad\"" : "";
    return `<tr><th>${name}</th><td${bad}>${v}</td></tr>`;
  });
  rows.splice(1, 0, `<tr><th>rate</th><td>${state.fps.toFixed(0)} frames/s</td></tr>`);
  document.getElementById("counters").innerHTML = rows.join("");
  text("by-type", Object.entries(state.by_type).map(([k, n]) => `${k} ${n}`).join(", "));
}

function showPort(state) {
  text("port", state.port);
  const el = document.getElementById("port-state");
  el.className = state.state;
  el.textContent = state.state === "open" ? "port open"
    : `waiting for the port to return (${state.error || "closed"})`;
  text("device", state.device || "no device info yet");
  text("status", state.status || "no status frame yet");
}

function draw(state) {
  setEarth(state.earth_frame || "ENU");
  showPort(state);
  showCounters(state);
  const o = state.orientation;
  if (o) {
    const [w, x, y, z] = o.q;
    board.quaternion.set(x, y, z, w);
    document.getElementById("flags").innerHTML = o.flag_bits.map(([name, on]) =>
      `<span class="${on ? "on" : ""}">${name}</span>`).join("");
    text("time", `t ${(o.t_us / 1e6).toFixed(3)} s (sensor)   flags 0x${
      o.flags.toString(16).padStart(4, "0")}`);
  }
  resize();
  renderer.render(scene, camera);
  view.draws += 1;
  view.state = state;
  if (o) {
    const qd = new THREE.Quaternion();
    board.matrixWorld.decompose(new THREE.Vector3(), qd, new THREE.Vector3());
    const q = [qd.w, qd.x, qd.y, qd.z];
    const [yaw, pitch, roll] = eulerZyxDeg(q);
    text("yaw", signed(yaw, 2));
    text("pitch", signed(pitch, 2));
    text("roll", signed(roll, 2));
    text("quaternion", `w ${signed(q[0], 5)}  x ${signed(q[1], 5)}  y ${signed(q[2], 5)}  z ${
      signed(q[3], 5)}`);
    view.drawn = { update: state.update, t_us: o.t_us, q, ypr_deg: [yaw, pitch, roll] };
  }
}

text("three-version", `r${THREE.REVISION}`);
setEarth("ENU");
resize();
renderer.render(scene, camera);
window.addEventListener("resize", () => { resize(); renderer.render(scene, camera); });

// Events are drawn once per animation frame, the latest only: a slow renderer (no GPU) skips
// states instead of falling behind the stream. Paused, the board and the angles hold still
// while the counters go on.
let pending = null;
let paused = false;
function drawPending() {
  const state = pending;
  pending = null;
  if (state) draw(state);
}
function receive(state) {
  if (paused && view.drawn) {
    showPort(state);
    showCounters(state);
    view.state = state;
    return;
  }
  if (!pending) requestAnimationFrame(drawPending);
  pending = state;
}
const pauseButton = document.getElementById("pause");
view.pause = (on) => {
  paused = on;
  if (on) pending = null;  // a draw already asked for finds nothing to draw
  pauseButton.textContent = on ? "resume" : "pause";
  pauseButton.classList.toggle("on", on);
  return view.drawn;
};
pauseButton.addEventListener("click", () => view.pause(!paused));

const events = new EventSource("events");
events.onmessage = (e) => receive(JSON.parse(e.data));
events.onerror = () => {
  const el = document.getElementById("port-state");
  el.className = "waiting";
  el.textContent = "qimu view is not answering (stopped?); retrying";
};
