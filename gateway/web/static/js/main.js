// The page: wires the controls, the stream, the clock and the views together, and exposes the
// player's state on window.storymotion for tests and for people poking at it in the console.

import { ApiError, describeError, errorTarget, generateFile, getBytes, getJSON, setApiKey, streamGenerate } from "./api.js";
import { Cast } from "./cast.js";
import { boneList, headingDeg, skeletonFromMessage } from "./fk.js";
import { Clock, Motion } from "./motion.js";
import { Timeline } from "./timeline.js";
import { View2D } from "./view2d.js";

const $ = (id) => document.getElementById(id);

const state = {
  status: "loading", // loading | ready | streaming | done | error | file
  scene: null, // the Scene object drawn (selected, or edited JSON)
  sceneJsonText: "", // the JSON text last loaded into the editor (to see if it was edited)
  undrawnObstacleKinds: [], // kinds of the scene's obstacles the views do not know (obstacles.js)
  plan: null,
  picks: [],
  metrics: null,
  sources: [],
  attribution: null,
  motion: null,
  lastError: null,
  stream: null,
  result: null, // the last result's {inputPlan, contentHash, request, fromStory}: what an edit sends back
  lastEdit: null, // {fromFrame, changedSegment, framesSent} of the last edit
  undo: [], // results before each edit, newest last
  view3d: null,
  view3dError: null,
  characterError: null,
  segment: -1,
  trail: [],
  exampleText: null, // the text of the example story last loaded
};
const clock = new Clock();
const view2d = new View2D($("view2d"), (seg, target) => editSegment(seg, { target }));
const timeline = new Timeline($("timeline"), (tS) => {
  if (state.motion) clock.seekFrame(Math.round(tS * state.motion.fps));
}, (seg, changes) => editSegment(seg, changes));
// a story with several characters: a labelled timeline row each, the others drawn beside the first
const cast = new Cast($("cast"), (tS) => {
  if (state.motion) clock.seekFrame(Math.round(tS * state.motion.fps));
});

// ---------------------------------------------------------------------------------- errors

const ERROR_SLOTS = { apikey: "apikey-error", story: "story-error", scene: "scene-error", generate: "generate-error",
  download: "download-error", drop: "drop-error" };

function clearErrors() {
  for (const id of Object.values(ERROR_SLOTS)) {
    $(id).textContent = "";
    $(id).hidden = true;
  }
  $("story").removeAttribute("aria-invalid");
  state.lastError = null;
}

/** Show err next to the control it concerns; `fallback` is the slot for errors of no field. */
function showError(err, fallback = "generate") {
  const apiErr = err instanceof ApiError ? err : new ApiError({ type: "client_error", message: String(err.message || err) });
  let target = errorTarget(apiErr);
  if (target === "generate") target = fallback;
  if (target === "apikey") $("connection").open = true;
  const slot = $(ERROR_SLOTS[target]);
  slot.textContent = describeError(apiErr);
  slot.hidden = false;
  if (target === "story") $("story").setAttribute("aria-invalid", "true");
  state.lastError = { ...apiErr.toJSON(), target, text: slot.textContent };
  console.warn("storymotion:", state.lastError);
}

// ---------------------------------------------------------------------------------- scenes and stories

async function loadSceneList() {
  try {
    const names = await getJSON("v1/scenes");
    const select = $("scene-select");
    select.replaceChildren(...names.map((n) => new Option(n, n)));
    if (!names.length) throw new ApiError({ type: "not_found", message: "The gateway has no scenes.", field: "scene_name" });
    select.value = names.includes("park") ? "park" : names[0];
    await selectScene(select.value);
  } catch (err) {
    showError(err, "scene");
  }
}

async function selectScene(name) {
  try {
    const scene = await getJSON(`v1/scenes/${encodeURIComponent(name)}`);
    setScene(scene);
    state.sceneJsonText = JSON.stringify(scene, null, 2);
    $("scene-json").value = state.sceneJsonText;
    const stories = [...$("story-example").options].map((o) => o.value);
    if (!$("story").value.trim() && stories.includes(name)) {
      $("story-example").value = name;
      await selectStory(name);
    }
  } catch (err) {
    showError(err, "scene");
  }
}

function setScene(scene) {
  state.scene = scene;
  drawScene(scene);
}

function drawScene(scene) {
  view2d.setScene(scene);
  if (state.view3d) state.view3d.setScene(scene);
  state.undrawnObstacleKinds = view2d.obstacles.undrawn;
  if (state.undrawnObstacleKinds.length) {
    console.warn(`storymotion: obstacles of kind ${state.undrawnObstacleKinds.join(", ")} are not drawn by this player`);
  }
}

/** A scene of bare ground around root positions [[x, y, z], ...], 2 m of margin, whole metres. */
function groundAround(roots, name) {
  const xs = roots.map((r) => r[0]), zs = roots.map((r) => r[2]);
  const lo = [Math.floor(Math.min(...xs) - 2), Math.floor(Math.min(...zs) - 2)];
  const hi = [Math.ceil(Math.max(...xs) + 2), Math.ceil(Math.max(...zs) + 2)];
  return { name, bounds: { min: lo, max: hi }, locations: [], obstacles: [] };
}

async function loadStoryList() {
  try {
    const names = await getJSON("examples/stories.json");
    $("story-example").append(...names.map((n) => new Option(n, n)));
  } catch {
    // examples are a convenience; writing a story still works
  }
}

async function selectStory(name) {
  if (!name) return;
  const response = await fetch(`examples/stories/${encodeURIComponent(name)}`);
  if (response.ok) state.exampleText = $("story").value = (await response.text()).trim();
}

/** The GenerateRequest of the form (throws an ApiError naming the field for bad input). */
function buildRequest() {
  const story = $("story").value.trim();
  if (!story) throw new ApiError({ type: "validation_error", message: "Write a story first.", field: "story" });
  const request = {
    story,
    scene: null,
    scene_name: $("scene-select").value || null,
    seed: Number.parseInt($("seed").value, 10) || 0,
    fps: 30,
    blend_method: $("blend").value,
    backend: $("backend").value,
  };
  if ($("rig").value) request.rig = { name: $("rig").value };
  const text = $("scene-json").value;
  if (text.trim() && text !== state.sceneJsonText) {
    let scene;
    try {
      scene = JSON.parse(text);
    } catch (exc) {
      throw new ApiError({ type: "validation_error", message: `The scene JSON does not parse: ${exc.message}`, field: "scene" });
    }
    request.scene = scene;
    request.scene_name = null;
    setScene(scene);
  }
  return request;
}

// ---------------------------------------------------------------------------------- character

/** The rigs the gateway holds, into the rig select (none: only the database skeleton). */
async function loadRigList() {
  try {
    const rigs = await getJSON("v1/rigs");
    const select = $("rig");
    const chosen = select.value;
    select.replaceChildren(new Option("database skeleton", ""), ...rigs.map((r) => new Option(r.name, r.name)));
    select.value = rigs.some((r) => r.name === chosen) ? chosen : "";
  } catch {
    // an older gateway or a fake one: the database skeleton only
  }
  await loadCharacter();
}

/** The skinned character of the chosen rig (GET v1/character.glb); the skeleton view without one. */
async function loadCharacter() {
  if (!state.view3d) return;
  const rig = $("rig").value;
  try {
    const { loadCharacter: parse } = await import("./character.js");
    const loaded = await parse(await getBytes(`v1/character.glb${rig ? `?rig=${encodeURIComponent(rig)}` : ""}`));
    state.view3d.setCharacter(loaded);
    state.characterError = null;
  } catch (err) {
    state.view3d.setCharacter(null);
    state.characterError = String(err && err.message ? err.message : err);
    console.info(`storymotion: no character body (${state.characterError}); drawing the skeleton`);
  }
  const m = state.motion;
  if (m) state.view3d.setSkeleton(m.njoints + m.skeleton.endSites.length, boneList(m.skeleton), m.skeleton.names);
}

// ---------------------------------------------------------------------------------- generate

function stopStream() {
  if (state.stream) state.stream.close();
  state.stream = null;
  $("stop").disabled = true;
  $("generate").disabled = false;
}

function generate() {
  clearErrors();
  let request;
  try {
    request = buildRequest();
  } catch (err) {
    showError(err);
    return;
  }
  stopStream();
  resetMotion();
  if (!request.scene) drawScene(state.scene); // (after a dropped file, the selected scene again)
  state.status = "streaming";
  $("generate").disabled = true;
  $("stop").disabled = false;
  setStatus("Planning…");
  state.stream = streamGenerate(request, {
    onCast(msg) {
      if (cast.finishes(msg)) {
        cast.finish(msg);
        return;
      }
      cast.start(msg);
      $("timeline").hidden = true; // every character has its row in #cast, the first included
    },
    onPlan(msg) {
      cast.plan(msg);
      if (cast.active && msg.character !== cast.first) return;
      state.plan = msg.plan;
      const skeleton = skeletonFromMessage(msg.skeleton);
      setMotion(new Motion(skeleton, msg.fps || msg.plan.fps || 30, msg.nframes));
      view2d.setPlan(msg.plan);
      if (state.view3d) state.view3d.setPlan(msg.plan);
      timeline.setPlan(msg.plan);
      clock.playing = true;
    },
    onPick(pick, msg) {
      cast.pick(pick, msg);
      if (cast.active && msg.character !== cast.first) return;
      state.picks.push(pick);
      timeline.setPick(pick);
    },
    onFrames(frames, msg) {
      cast.frames(frames, msg);
      if (cast.active && msg.character !== cast.first) return;
      if (!state.motion) return;
      state.motion.addWireFrames(frames);
      setStatus(`Receiving frames ${state.motion.received} / ${state.motion.nframes}`);
    },
    onDone(msg) {
      if (cast.active) {
        if (msg.character === cast.first) state.firstDone = msg;
        if (!cast.done(msg)) return;
        msg = castDone(state.firstDone);
      }
      const m = state.motion;
      rememberResult(msg, request);
      if (msg.plan) {
        // The plan message had the scheduler's estimates; the segments as generated (a walk
        // lasts until the character arrives) replace them.
        state.plan = msg.plan;
        view2d.setPlan(msg.plan);
        if (state.view3d) state.view3d.setPlan(msg.plan);
        timeline.setPlan(msg.plan);
        for (const pick of state.picks) timeline.setPick(pick);
      }
      if (m && typeof msg.nframes === "number" && msg.nframes > 0 && m.contiguous >= msg.nframes) {
        m.nframes = msg.nframes;
      }
      if (m && m.contiguous < m.nframes) {
        // Fewer frames than announced: play what came rather than wait for the rest forever.
        console.warn(`storymotion: stream ended with ${m.contiguous} of ${m.nframes} frames`);
        m.nframes = m.contiguous;
      }
      state.status = "done";
      state.metrics = msg.metrics || null;
      state.sources = msg.sources || [];
      state.attribution = msg.attribution || null;
      showMetrics();
      stopStream();
      setStatus(`Done: ${state.motion ? state.motion.received : 0} frames`);
    },
    onError(err) {
      state.status = "error";
      stopStream();
      showError(err);
      setStatus("Failed");
    },
  });
}

/** Every character's done has come: the first character (the one the page plays) holds its last
 * frame until the longest character ends, so the clock runs over the whole story. */
function castDone(first) {
  const m = state.motion;
  const longest = Math.max(...cast.names.map((n) => {
    const member = cast.members.get(n);
    return member.motion ? member.motion.contiguous : 0;
  }));
  if (m && m.contiguous > 0 && longest > m.contiguous) {
    const last = m.frames[m.contiguous - 1];
    const from = m.contiguous;
    m.nframes = longest;
    for (let k = from; k < longest; k++) m.setFrame(k, last);
  }
  return { ...first, nframes: Math.max(longest, first.nframes || 0) };
}

// ---------------------------------------------------------------------------------- edits

/** What an edit sends back: the result's plan input, content hash and the request that made it. */
function rememberResult(msg, request) {
  state.result = msg.input_plan
    ? { inputPlan: msg.input_plan, contentHash: msg.content_hash, request, fromStory: Boolean(request.story) }
    : null;
  view2d.editable = Boolean(state.result); // its walks' ends can be dragged
  view2d.version += 1;
}

/** The input segment (of the plan input) a timed segment came from, with `changes` applied. */
function applyEdit(segment, changes) {
  if ("duration_s" in changes) segment.duration_s = changes.duration_s;
  if ("text" in changes) {
    segment.text = changes.text;
    if (segment.kind === "action") delete segment.action; // the action is what the new text says
  }
  if ("target" in changes) {
    segment.target = changes.target; // a named place dragged elsewhere becomes a position
    delete segment.place;
  }
}

/**
 * Change a segment (changes: {duration_s, text, target}: its duration, its text, where its walk
 * goes) and regenerate: the frames before the first changed segment are kept (the gateway sends
 * only the tail, `from_frame` on); the redone segments are marked, and "Undo edit" brings the
 * previous result back. After a story the first edit regenerates in full (a story's result is
 * not a plan's: its hash does not cover a plan), later ones only the tail.
 */
function editSegment(seg, changes) {
  const result = state.result;
  if (!result || state.status === "streaming") return;
  const match = /^plan\.segments\[(\d+)\]$/.exec(seg.source || "");
  const i = match ? Number(match[1]) : seg.index;
  const edited = structuredClone(result.inputPlan);
  if (!edited.segments[i]) return;
  applyEdit(edited.segments[i], changes);
  const request = { ...result.request, plan: edited };
  delete request.story;
  if (!result.fromStory) {
    request.previous = { plan: result.inputPlan, seed: result.request.seed || 0, content_hash: result.contentHash };
  }
  state.undo.push({ motion: state.motion, plan: state.plan, picks: state.picks, result, lastEdit: state.lastEdit });
  $("undo-edit").disabled = false;
  const old = state.motion;
  const oldPicks = state.picks;
  let planned = false;
  clearErrors();
  state.status = "streaming";
  state.picks = [];
  setStatus("Regenerating the changed segments…");
  state.stream = streamGenerate(request, {
    onPlan(msg) {
      planned = true;
      const from = msg.from_frame || 0;
      const motion = new Motion(old.skeleton, msg.fps || 30, msg.nframes);
      for (let k = 0; k < Math.min(from, old.contiguous); k++) motion.setFrame(k, old.frames[k]);
      state.lastEdit = { fromFrame: from, changedSegment: null, framesSent: 0 };
      state.plan = msg.plan;
      setMotion(motion);
      view2d.setPlan(msg.plan);
      if (state.view3d) state.view3d.setPlan(msg.plan);
      timeline.setPlan(msg.plan);
    },
    onPick(pick) {
      state.picks.push(pick);
      timeline.setPick(pick);
    },
    onFrames(frames) {
      state.motion.addWireFrames(frames);
      state.lastEdit.framesSent += frames.length;
    },
    onDone(msg) {
      rememberResult(msg, request);
      state.plan = msg.plan || state.plan;
      timeline.setPlan(state.plan);
      for (const pick of state.picks) timeline.setPick(pick);
      const changed = typeof msg.changed_segment === "number" ? msg.changed_segment : 0;
      state.lastEdit.changedSegment = changed;
      timeline.markRedone(changed);
      if (typeof msg.nframes === "number" && msg.nframes > 0) state.motion.nframes = msg.nframes;
      state.status = "done";
      state.metrics = msg.metrics || null;
      showMetrics();
      stopStream();
      setStatus(`Done: redone from frame ${state.lastEdit.fromFrame} (segment ${changed + 1} on)`);
    },
    onError(err) {
      state.status = "error";
      stopStream();
      if (!planned) { // refused before any frame (a target inside an obstacle): the result stays
        state.undo.pop();
        state.picks = oldPicks;
        view2d.version += 1;
        $("undo-edit").disabled = state.undo.length === 0;
      }
      showError(err);
      setStatus("Edit failed");
    },
  });
}

function undoEdit() {
  const last = state.undo.pop();
  if (!last || state.status === "streaming") return;
  Object.assign(state, { plan: last.plan, picks: last.picks, result: last.result, lastEdit: last.lastEdit });
  setMotion(last.motion);
  view2d.setPlan(last.plan);
  if (state.view3d) state.view3d.setPlan(last.plan);
  timeline.setPlan(last.plan);
  for (const pick of last.picks) timeline.setPick(pick);
  $("undo-edit").disabled = state.undo.length === 0;
  setStatus("Edit undone");
}

function resetMotion() {
  cast.clear();
  state.firstDone = null;
  $("timeline").hidden = false;
  state.undo = [];
  state.result = null;
  view2d.editable = false;
  state.lastEdit = null;
  $("undo-edit").disabled = true;
  state.plan = null;
  state.picks = [];
  state.metrics = null;
  state.sources = [];
  state.attribution = null;
  state.segment = -1;
  $("metrics").replaceChildren();
  $("sources").textContent = "";
  timeline.setPlan(null);
  view2d.setPlan(null);
  if (state.view3d) state.view3d.setPlan(null);
  setMotion(null);
}

function setMotion(motion) {
  state.motion = motion;
  state.trail = [];
  clock.setMotion(motion);
  if (motion && state.view3d) {
    state.view3d.setSkeleton(motion.njoints + motion.skeleton.endSites.length, boneList(motion.skeleton),
      motion.skeleton.names);
  }
}

function showMetrics() {
  const dl = $("metrics");
  dl.replaceChildren();
  const labels = { trajectory_error_m: ["Trajectory error", "m"], foot_sliding_mps: ["Foot sliding", "m/s"],
    physics_error_m: ["Physics error", "m"] };
  for (const [key, value] of Object.entries(state.metrics || {})) {
    const [label, unit] = labels[key] || [key, ""];
    const dt = document.createElement("dt");
    dt.textContent = label;
    const dd = document.createElement("dd");
    dd.textContent = typeof value === "number" ? `${value.toFixed(3)} ${unit}` : String(value);
    dl.append(dt, dd);
  }
  const n = state.sources.length;
  $("sources").textContent = [n ? `${n} source clip${n > 1 ? "s" : ""}` : "", state.attribution || ""]
    .filter(Boolean).join(" · ");
}

async function download(format) {
  clearErrors();
  let request;
  try {
    request = buildRequest();
  } catch (err) {
    showError(err, "download");
    return;
  }
  const button = $(`download-${format}`);
  button.disabled = true;
  try {
    const blob = await generateFile(request, format);
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = `storymotion-${request.scene_name || "scene"}-seed${request.seed}.${format}`;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  } catch (err) {
    showError(err, "download");
  } finally {
    button.disabled = false;
  }
}

// ---------------------------------------------------------------------------------- BVH drop

async function playBvhText(text, name = "file.bvh") {
  clearErrors();
  stopStream();
  try {
    const { loadBvhText } = await import("./bvhfile.js");
    const { skeleton, frames, fps } = loadBvhText(text);
    if (!frames.length) throw new Error("the file has no frames");
    resetMotion();
    const motion = new Motion(skeleton, fps, frames.length);
    frames.forEach((f, i) => motion.setFrame(i, f));
    setMotion(motion);
    // The file has nothing to do with the selected scene: draw plain ground around its path
    // (the selected scene comes back on Generate or when another scene is picked).
    drawScene(groundAround(motion.rootPositions(), name));
    state.status = "file";
    clock.playing = true;
    setStatus(`Playing ${name}: ${frames.length} frames at ${fps.toFixed(0)} fps`);
  } catch (err) {
    showError(new ApiError({ type: "bvh_error", message: `Cannot play ${name}: ${err.message}` }), "drop");
  }
}

function setupDrop() {
  const overlay = $("drop-overlay");
  document.addEventListener("dragover", (e) => {
    e.preventDefault();
    overlay.hidden = false;
  });
  document.addEventListener("dragleave", (e) => {
    if (e.relatedTarget === null) overlay.hidden = true;
  });
  document.addEventListener("drop", async (e) => {
    e.preventDefault();
    overlay.hidden = true;
    const file = e.dataTransfer && e.dataTransfer.files[0];
    if (file) await playBvhText(await file.text(), file.name);
  });
}

// ---------------------------------------------------------------------------------- transport and loop

function setStatus(text) {
  $("status").textContent = text;
}

function setupTransport() {
  $("play").addEventListener("click", () => {
    if (!state.motion) return;
    if (!clock.playing && state.motion.complete && clock.currentFrame >= state.motion.nframes - 1) clock.seekFrame(0);
    clock.playing = !clock.playing;
  });
  $("scrub").addEventListener("input", (e) => clock.seekFrame(Number(e.target.value)));
  $("speed").addEventListener("change", (e) => (clock.speed = Number(e.target.value)));
  $("loop").addEventListener("change", (e) => (clock.loop = e.target.checked));
  $("camera").addEventListener("change", (e) => state.view3d && state.view3d.setCameraMode(e.target.value));
  clock.speed = Number($("speed").value);
  clock.loop = $("loop").checked;
  document.addEventListener("keydown", (e) => {
    if (["TEXTAREA", "INPUT", "SELECT", "BUTTON"].includes(e.target.tagName)) return;
    if (e.code === "Space") {
      e.preventDefault();
      $("play").click();
    } else if ((e.code === "ArrowLeft" || e.code === "ArrowRight") && state.motion) {
      // one frame (shift: one second) back or forward, paused
      e.preventDefault();
      const step = (e.shiftKey ? Math.round(state.motion.fps) : 1) * (e.code === "ArrowLeft" ? -1 : 1);
      clock.playing = false;
      clock.seekFrame(clock.currentFrame + step);
    }
  });
}

function trail() {
  const m = state.motion;
  if (!m) return [];
  for (let i = state.trail.length; i < m.contiguous; i++) state.trail.push(m.frames[i].root);
  return state.trail;
}

let lastTs = null;
let lastDrawKey = "";
function frameLoop(ts) {
  // (dt capped so a stalled tab does not jump, but loosely: software WebGL may run at a few fps)
  const dt = lastTs === null ? 0 : Math.min(0.25, (ts - lastTs) / 1000);
  lastTs = ts;
  clock.tick(dt);
  const m = state.motion;
  const f = clock.currentFrame;
  const pose = m ? m.pose(f) : null;
  const seg = m && m.frames[f] && m.frames[f].segment >= 0 ? m.frames[f].segment : -1;
  state.segment = state.plan ? timeline.update(clock.timeS) : seg;
  if (cast.active) cast.update(clock.timeS);
  const others = cast.active ? cast.others(f) : [];
  const received = others.reduce((n, o) => n + o.trail.length, 0);
  const key = `${m ? m.contiguous : -1}|${pose ? f : -1}|${state.segment}|${view2d.version}|${received}`;
  if (key !== lastDrawKey) {
    view2d.draw({ trail: trail(), current: pose ? f : -1, heading: pose ? headingDeg(pose.globalRot) : null,
      segment: state.segment, name: cast.active ? cast.first : null, others });
    lastDrawKey = key;
  }
  if (state.view3d) {
    if (cast.active || state.view3d.othersGroup) {
      state.view3d.setOthers(others, cast.active ? cast.first : null, pose ? m.frames[f].root : null);
    }
    state.view3d.setPose(pose ? pose.positions : null, pose ? m.frames[f] : null);
    state.view3d.render();
  }
  const scrub = $("scrub");
  scrub.max = String(Math.max(0, (m ? m.nframes : 1) - 1));
  if (document.activeElement !== scrub) scrub.value = String(f);
  scrub.style.setProperty("--loaded", `${m && m.nframes ? (100 * m.contiguous) / m.nframes : 0}%`);
  $("time").textContent = m
    ? `${clock.timeS.toFixed(2)} / ${m.durationS.toFixed(2)} s · frame ${f + 1} / ${m.nframes}${clock.buffering ? " · buffering" : ""}`
    : "—";
  $("play").textContent = clock.playing ? "❚❚ Pause" : "▶ Play";
  requestAnimationFrame(frameLoop);
}

// ---------------------------------------------------------------------------------- test/console hook

window.storymotion = {
  get status() { return state.status; },
  /** A story with several characters: {names, members: [{name, frames, nframes, segments, picks, done,
   * rowBlocks, label}], spacing}; null for one character. */
  get cast() { return cast.active ? { names: [...cast.names], members: cast.summary(), spacing: cast.spacing } : null; },
  /** A character's root [x, y, z] at frame i (its last after its end), or null. */
  castRoot(name, i = clock.currentFrame) {
    const m = cast.members.get(name);
    if (!m || !m.motion || !m.motion.contiguous) return null;
    return Array.from(m.motion.frames[Math.min(i, m.motion.contiguous - 1)].root);
  },
  /** The other characters in the 3D view: {name: {body, visible, joints}} ({} without a 3D view). */
  get othersDrawn() { return state.view3d ? state.view3d.othersDrawn() : {}; },
  get lastEdit() { return state.lastEdit || null; },
  get undoDepth() { return state.undo ? state.undo.length : 0; },
  /** Page coordinates of the map handle at the end of segment `index`'s walk, or null. */
  targetHandle(index) { return view2d.handleClientXY(index); },
  frameRoot(i) { return state.motion && state.motion.frames[i] ? Array.from(state.motion.frames[i].root) : null; },
  get framesReceived() { return state.motion ? state.motion.received : 0; },
  get nframes() { return state.motion ? state.motion.nframes : 0; },
  get complete() { return state.motion ? state.motion.complete : false; },
  get done() { return state.status === "done"; },
  get playing() { return clock.playing; },
  get currentFrame() { return clock.currentFrame; },
  get timeS() { return clock.timeS; },
  get speed() { return clock.speed; },
  get segment() { return state.segment; },
  get plan() { return state.plan; },
  get picks() { return state.picks; },
  get metrics() { return state.metrics; },
  get scene() { return state.scene; },
  get undrawnObstacleKinds() { return state.undrawnObstacleKinds; },
  get lastError() { return state.lastError; },
  get view3d() { return state.view3d !== null; },
  get view3dError() { return state.view3dError; },
  /** The skinned body: {loaded, shown} (loaded: the gateway's character GLB; shown: drawn now). */
  get character() {
    const v = state.view3d;
    return { loaded: !!(v && v.loaded), shown: !!(v && v.bodyShown), error: state.characterError };
  },
  /** World positions of the body's bones (three.js, after skinning's pose), flat, or null. */
  characterJointPositions() {
    const v = state.view3d;
    return v && v.character ? v.character.jointPositions() : null;
  },
  get skeleton() { return state.motion ? { names: state.motion.skeleton.names, parents: state.motion.skeleton.parents } : null; },
  rootPositions() { return state.motion ? state.motion.rootPositions() : []; },
  /** Frame i as received: {root: [3], rotations: [[w, x, y, z] * J], segment}, or null. */
  frame(i = clock.currentFrame) {
    const f = state.motion && state.motion.frames[i];
    if (!f) return null;
    const rotations = [];
    for (let j = 0; j < state.motion.njoints; j++) rotations.push(Array.from(f.rotations.subarray(4 * j, 4 * j + 4)));
    return { root: Array.from(f.root), rotations, segment: f.segment };
  },
  /** FK world positions of frame i: joints then end sites, flat [x, y, z, ...] (metres). */
  jointPositions(i = clock.currentFrame) {
    const p = state.motion && state.motion.pose(i);
    return p ? Array.from(p.positions) : null;
  },
  play() { clock.playing = true; },
  pause() { clock.playing = false; },
  seek(frame) { clock.seekFrame(frame); },
  generate,
  playBvhText,
};

// ---------------------------------------------------------------------------------- start

async function start() {
  setupTransport();
  setupDrop();
  $("generate").addEventListener("click", generate);
  $("stop").addEventListener("click", () => {
    stopStream();
    if (state.status === "streaming") state.status = "ready";
    setStatus("Stopped");
  });
  $("undo-edit").addEventListener("click", () => undoEdit());
  $("download-bvh").addEventListener("click", () => download("bvh"));
  $("download-json").addEventListener("click", () => download("json"));
  $("download-glb").addEventListener("click", () => download("glb"));
  $("show-skeleton").addEventListener("change", (e) => state.view3d && state.view3d.setShowSkeleton(e.target.checked));
  $("rig").addEventListener("change", () => loadCharacter());
  $("scene-select").addEventListener("change", (e) => selectScene(e.target.value));
  $("story-example").addEventListener("change", (e) => selectStory(e.target.value));
  $("story").addEventListener("input", () => {
    $("story").removeAttribute("aria-invalid");
    if ($("story").value.trim() !== state.exampleText) $("story-example").value = ""; // edited: not the example
  });
  const KEY_STORE = "storymotion.apiKey";
  $("api-key").value = sessionStorage.getItem(KEY_STORE) || "";
  setApiKey($("api-key").value);
  $("api-key").addEventListener("change", async () => {
    setApiKey($("api-key").value);
    sessionStorage.setItem(KEY_STORE, $("api-key").value.trim());
    clearErrors();
    await loadSceneList();
    await loadRigList();
  });
  try {
    const { View3D } = await import("./view3d.js");
    state.view3d = new View3D($("view3d"));
    state.view3d.setScene(null);
  } catch (err) {
    state.view3dError = String(err && err.message ? err.message : err);
    const note = document.createElement("p");
    note.className = "view3d-note";
    note.textContent = `3D view unavailable (${state.view3dError}). The top-down view still works.`;
    $("view3d").appendChild(note);
  }
  await loadStoryList();
  await loadSceneList();
  await loadRigList();
  if (state.status === "loading") state.status = "ready";
  setStatus("Ready");
  requestAnimationFrame(frameLoop);
}

start();
