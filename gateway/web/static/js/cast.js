// A story with several characters: the stream's CastMessage names them, and every later message
// carries its `character`. The page plays the first character as it plays any story (3D body,
// metrics, downloads); this keeps every character's plan, picks and frames, gives each a
// labelled timeline row, and hands the views the others' poses and trails to draw beside it.

import { boneList, skeletonFromMessage } from "./fk.js";
import { Motion } from "./motion.js";
import { Timeline } from "./timeline.js";

export const CHARACTER_COLOURS = ["#ff4d6d", "#4ecdc4", "#ffd166", "#b388ff", "#7bd389", "#ff9f5a"];

export class Cast {
  /** root: the element the rows go in; onSeekS(t): a row's segment was clicked. */
  constructor(root, onSeekS) {
    this.root = root;
    this.onSeekS = onSeekS;
    this.names = [];
    this.members = new Map(); // name -> {name, colour, plan, picks, motion, timeline, done, trail}
    this.spacing = null;
    this.warnings = [];
  }

  get active() {
    return this.names.length > 0;
  }

  get first() {
    return this.names[0] || null;
  }

  clear() {
    this.names = [];
    this.members.clear();
    this.spacing = null;
    this.warnings = [];
    this.root.replaceChildren();
    this.root.hidden = true;
  }

  /** The CastMessage: one labelled row per character, in the cast's order. A stream whose
   * frames come as they are final starts with one not `final` (no spacing yet): the final one
   * comes before the done messages (finish). */
  start(msg) {
    this.clear();
    this.names = [...msg.characters];
    this.final = msg.final !== false;
    this.spacing = msg.spacing || null;
    this.warnings = msg.warnings || [];
    this.root.hidden = false;
    this.names.forEach((name, i) => {
      const row = document.createElement("div");
      row.className = "cast-row";
      row.dataset.character = name;
      const label = document.createElement("div");
      label.className = "cast-label";
      label.textContent = name;
      label.style.borderLeftColor = CHARACTER_COLOURS[i % CHARACTER_COLOURS.length];
      const track = document.createElement("div");
      track.className = "cast-timeline";
      row.append(label, track);
      this.root.appendChild(row);
      this.members.set(name, { name, colour: CHARACTER_COLOURS[i % CHARACTER_COLOURS.length], plan: null,
        picks: [], motion: null, timeline: new Timeline(track, this.onSeekS), done: null, trail: [], row });
    });
    this._showWarnings();
  }

  /** True when `msg` is the final CastMessage of a stream this cast started. */
  finishes(msg) {
    return this.active && !this.final && msg.final !== false;
  }

  /** The final CastMessage: how the characters were kept apart, as generated. */
  finish(msg) {
    this.final = true;
    this.spacing = msg.spacing || null;
    this.warnings = msg.warnings || [];
    this._showWarnings();
  }

  _showWarnings() {
    const old = this.root.querySelector(".tl-plan-warnings");
    if (old) old.remove();
    if (this.warnings.length) {
      const warn = document.createElement("div");
      warn.className = "tl-plan-warnings";
      warn.textContent = `⚠ ${this.warnings.join(" · ")}`;
      this.root.appendChild(warn);
    }
  }

  member(msg) {
    return msg && msg.character ? this.members.get(msg.character) || null : null;
  }

  plan(msg) {
    const m = this.member(msg);
    if (!m) return;
    m.plan = msg.plan;
    m.motion = new Motion(skeletonFromMessage(msg.skeleton), msg.fps || 30, msg.nframes);
    m.bones = boneList(m.motion.skeleton);
    m.timeline.setPlan(msg.plan);
  }

  pick(pick, msg) {
    const m = this.member(msg);
    if (!m) return;
    m.picks.push(pick);
    m.timeline.setPick(pick);
  }

  frames(frames, msg) {
    const m = this.member(msg);
    if (m && m.motion) m.motion.addWireFrames(frames);
  }

  /** A character's done; true once every character's has come. */
  done(msg) {
    const m = this.member(msg);
    if (m) {
      m.done = msg;
      if (msg.plan) {
        m.plan = msg.plan;
        m.timeline.setPlan(msg.plan);
        for (const pick of m.picks) m.timeline.setPick(pick);
      }
      if (m.motion && typeof msg.nframes === "number" && msg.nframes > 0 && m.motion.contiguous >= msg.nframes) {
        m.motion.nframes = msg.nframes;
      }
    }
    return this.names.every((name) => this.members.get(name).done);
  }

  /** Every row's playhead at time t (seconds). */
  update(tS) {
    for (const m of this.members.values()) m.timeline.update(tS);
  }

  /** The characters other than the first at frame f: [{name, colour, root, positions, trail, bones}]
   * (a character whose motion has ended stands at its last frame). */
  others(f) {
    const out = [];
    for (const name of this.names.slice(1)) {
      const m = this.members.get(name);
      if (!m || !m.motion || !m.motion.contiguous) continue;
      const k = Math.min(f, m.motion.contiguous - 1);
      const pose = m.motion.pose(k);
      for (let i = m.trail.length; i < m.motion.contiguous; i++) m.trail.push(m.motion.frames[i].root);
      out.push({ name, colour: m.colour, root: Array.from(m.motion.frames[k].root), positions: pose ? pose.positions : null,
        frame: m.motion.frames[k], trail: m.trail.slice(0, k + 1), bones: m.bones, plan: m.plan });
    }
    return out;
  }

  /** What the test hook shows: per character its name, frames received, plan segments and picks. */
  summary() {
    return this.names.map((name) => {
      const m = this.members.get(name);
      return { name, frames: m.motion ? m.motion.received : 0, nframes: m.motion ? m.motion.nframes : 0,
        segments: m.plan ? m.plan.segments.length : 0, picks: m.picks.length, done: !!m.done,
        rowBlocks: m.row.querySelectorAll(".tl-seg").length, label: m.row.querySelector(".cast-label").textContent };
    });
  }
}
