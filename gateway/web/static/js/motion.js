// The motion the player shows: a skeleton plus frames that may still be arriving, and the
// playback clock. Pure logic (no DOM), so tests can drive it through window.storymotion.

import { forwardKinematics } from "./fk.js";

export class Motion {
  /**
   * skeleton: see fk.js; fps: frames per second; nframes: frames announced by the plan message
   * (the stream is complete when that many have arrived).
   */
  constructor(skeleton, fps, nframes) {
    this.skeleton = skeleton;
    this.fps = fps;
    this.nframes = nframes;
    this.frames = []; // frame index -> {root: [3], rotations: Float32Array(J*4), segment, translations}
    this.contiguous = 0; // frames 0..contiguous-1 have all arrived
    this.received = 0;
    this._fkCache = new Map();
  }

  get njoints() {
    return this.skeleton.parents.length;
  }

  /** Add wire frames: {frame, t, root: [x,y,z], rotations: [[w,x,y,z] * J], segment}. */
  addWireFrames(list) {
    const J = this.njoints;
    for (const f of list) {
      const rotations = new Float32Array(J * 4);
      for (let j = 0; j < J; j++) rotations.set(f.rotations[j], j * 4);
      this.setFrame(f.frame, { root: f.root, rotations, segment: f.segment ?? -1, translations: null });
    }
  }

  setFrame(index, frame) {
    if (!Number.isInteger(index) || index < 0) throw new Error(`bad frame index ${index}`);
    if (this.frames[index] === undefined) this.received += 1;
    this.frames[index] = frame;
    this._fkCache.delete(index);
    while (this.frames[this.contiguous] !== undefined) this.contiguous += 1;
    if (this.contiguous > this.nframes) this.nframes = this.contiguous;
  }

  get complete() {
    return this.nframes > 0 && this.contiguous >= this.nframes;
  }

  get durationS() {
    return Math.max(0, this.nframes - 1) / this.fps;
  }

  /** FK result {positions, globalRot} of frame i (cached), or null if it has not arrived. */
  pose(i) {
    const frame = this.frames[i];
    if (!frame) return null;
    let fk = this._fkCache.get(i);
    if (!fk) {
      fk = forwardKinematics(this.skeleton, frame.root, frame.rotations, frame.translations);
      if (this._fkCache.size > 4096) this._fkCache.clear();
      this._fkCache.set(i, fk);
    }
    return fk;
  }

  rootPositions() {
    const out = [];
    for (let i = 0; i < this.contiguous; i++) out.push(Array.from(this.frames[i].root));
    return out;
  }
}

/** Play/pause/scrub/speed/loop over a Motion whose tail may still be streaming in. */
export class Clock {
  constructor() {
    this.motion = null;
    this.timeS = 0;
    this.playing = false;
    this.speed = 1;
    this.loop = true;
    this.buffering = false;
  }

  setMotion(motion) {
    this.motion = motion;
    this.timeS = 0;
    this.buffering = false;
  }

  /** Advance by dt seconds of wall time. Waits at the last arrived frame while streaming. */
  tick(dtS) {
    const m = this.motion;
    if (!m || !this.playing || m.contiguous === 0) return;
    let t = this.timeS + dtS * this.speed;
    const lastArrivedS = (m.contiguous - 1) / m.fps;
    this.buffering = false;
    if (t > lastArrivedS) {
      if (!m.complete) {
        t = lastArrivedS;
        this.buffering = true;
      } else if (this.loop && m.durationS > 0) {
        t = t % (m.durationS + 1 / m.fps);
      } else {
        t = m.durationS;
        this.playing = false;
      }
    }
    this.timeS = t;
  }

  seekFrame(i) {
    const m = this.motion;
    if (!m) return;
    const last = Math.max(0, m.contiguous - 1);
    this.timeS = Math.min(Math.max(0, i), last) / m.fps;
  }

  get currentFrame() {
    const m = this.motion;
    if (!m || m.contiguous === 0) return 0;
    return Math.min(Math.round(this.timeS * m.fps), m.contiguous - 1);
  }
}
