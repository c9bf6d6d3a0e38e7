// A BVH file dropped on the page, read with three.js's BVHLoader (from npm, served by the
// gateway) and turned into the player's skeleton + frames (see fk.js for the conventions).
//
// BVHLoader adds each joint's OFFSET to its position channels; readers disagree there and we
// follow Blender: position channels on a non-root joint replace its offset (the Bandai files
// carry them on every joint). Units: our files are metres; a body taller than 5 units is taken
// to be in centimetres.

import { BVHLoader } from "three/addons/loaders/BVHLoader.js";
import { quatMulInto, quatRotateInto } from "./fk.js";

/** BVH text -> {skeleton, frames: [{root, rotations, translations, segment}], fps}. */
export function loadBvhText(text) {
  const { skeleton, clip } = new BVHLoader().parse(text);
  const bones = skeleton.bones;
  const index = new Map(bones.map((b, i) => [b, i]));
  const channelsHavePosition = bvhPositionChannels(text);
  // Joints are the non-end-site bones; end sites become end-site offsets of their parent.
  const joints = [], endSites = [];
  bones.forEach((b, i) => (b.name === "ENDSITE" && b.children.length === 0 ? endSites.push(i) : joints.push(i)));
  const jointIndex = new Map(joints.map((bi, j) => [bi, j]));
  const J = joints.length;
  const parents = joints.map((bi) => (bones[bi].parent && index.has(bones[bi].parent) ? jointIndex.get(index.get(bones[bi].parent)) : -1));
  const offsets = new Float64Array(J * 3);
  joints.forEach((bi, j) => offsets.set(bones[bi].position.toArray(), j * 3));
  const ends = endSites.map((bi) => ({ joint: jointIndex.get(index.get(bones[bi].parent)), offset: bones[bi].position.toArray() }));
  const tracks = new Map(clip.tracks.map((t) => [t.name, t]));
  const first = tracks.get(`${bones[joints[0]].name}.quaternion`) || clip.tracks[0];
  const T = first ? first.times.length : 0;
  const dt = T > 1 ? first.times[1] - first.times[0] : 1 / 30;
  // Units: our BVHs are metres; Bandai/CMU-style files are centimetres (a body > 5 units tall).
  const restHeight = estimateHeight(parents, offsets);
  const scale = restHeight > 5 ? 0.01 : 1;
  const frames = [];
  for (let t = 0; t < T; t++) {
    const rotations = new Float32Array(J * 4);
    const translations = new Float32Array(J * 3);
    let root = [0, 0, 0];
    joints.forEach((bi, j) => {
      const name = bones[bi].name;
      const q = tracks.get(`${name}.quaternion`);
      if (q) rotations.set([q.values[t * 4 + 3], q.values[t * 4], q.values[t * 4 + 1], q.values[t * 4 + 2]], j * 4);
      else rotations[j * 4] = 1;
      const p = tracks.get(`${name}.position`);
      // BVHLoader adds OFFSET to position channels; like Blender, the channels replace it.
      for (let k = 0; k < 3; k++) {
        const value = p ? p.values[t * 3 + k] : offsets[j * 3 + k];
        const local = channelsHavePosition.get(name) && parents[j] >= 0 ? value - offsets[j * 3 + k] : value;
        translations[j * 3 + k] = local * scale;
      }
      if (parents[j] < 0) root = [translations[j * 3], translations[j * 3 + 1], translations[j * 3 + 2]];
    });
    frames.push({ root, rotations, translations, segment: -1 });
  }
  const skel = {
    names: joints.map((bi) => bones[bi].name),
    parents,
    offsets: offsets.map((v) => v * scale),
    endSites: ends.map((e) => ({ joint: e.joint, offset: e.offset.map((v) => v * scale) })),
  };
  return { ...collapseStaticRoot(skel, frames), fps: 1 / dt };
}

/**
 * Like motioncore's reader: a root with exactly one child and no end site (Bandai's
 * `joint_Root`) that stands still on the ground is folded into that child frame by frame, so
 * joint 0 is the hips that move (and no bone is drawn from the floor to the hips).
 */
function collapseStaticRoot(skeleton, frames) {
  const J = skeleton.parents.length;
  const children = skeleton.parents.map((p, j) => (p === 0 ? j : -1)).filter((j) => j > 0);
  if (J < 2 || children.length !== 1 || children[0] !== 1 || skeleton.endSites.some((e) => e.joint === 0)) {
    return { skeleton, frames };
  }
  // (only a root that stays put: a moving one is the hips themselves, e.g. Hips -> Spine)
  const first = frames[0];
  const moves = frames.some((f) => [0, 1, 2].some((k) => Math.abs(f.translations[k] - first.translations[k]) > 1e-4) ||
    [0, 1, 2, 3].some((k) => Math.abs(f.rotations[k] - first.rotations[k]) > 1e-4));
  if (moves) return { skeleton, frames };
  const out = frames.map((f) => {
    const rotations = f.rotations.slice(4);
    const translations = f.translations.slice(3);
    quatMulInto(rotations, 0, f.rotations, 0, f.rotations, 4); // child global = root * child
    const world = new Float64Array(3);
    quatRotateInto(world, 0, f.rotations, 0, f.translations, 3);
    const root = [f.translations[0] + world[0], f.translations[1] + world[1], f.translations[2] + world[2]];
    translations.set(root, 0);
    return { root, rotations, translations, segment: f.segment };
  });
  return {
    skeleton: {
      names: skeleton.names.slice(1),
      parents: skeleton.parents.slice(1).map((p) => (p <= 0 ? -1 : p - 1)),
      offsets: skeleton.offsets.slice(3),
      endSites: skeleton.endSites.map((e) => ({ joint: e.joint - 1, offset: e.offset })),
    },
    frames: out,
  };
}

/** name -> whether that joint's CHANNELS line has position channels. */
function bvhPositionChannels(text) {
  const head = text.split(/\bMOTION\b/)[0];
  const out = new Map();
  let current = null;
  for (const line of head.split(/\r?\n/)) {
    const tok = line.trim().split(/\s+/);
    if (tok[0] === "ROOT" || tok[0] === "JOINT") current = tok[1];
    else if (tok[0] === "End") current = null;
    else if (tok[0] === "CHANNELS" && current) out.set(current, tok.some((c) => /position$/i.test(c)));
  }
  return out;
}

function estimateHeight(parents, offsets) {
  const y = new Float64Array(parents.length);
  let lo = 0, hi = 0;
  parents.forEach((p, j) => {
    y[j] = (p >= 0 ? y[p] : 0) + offsets[j * 3 + 1];
    lo = Math.min(lo, y[j]);
    hi = Math.max(hi, y[j]);
  });
  return hi - lo;
}
