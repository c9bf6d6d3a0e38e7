// Load a BVH with three.js's BVHLoader (the loader web players use) and print what it saw.
// usage: node three_bvh.mjs FILE.bvh  ->  {"bones": [...], "frames": N, "duration": s, "hips_first": [x,y,z]}
import { readFileSync } from "node:fs";
import { BVHLoader } from "three/examples/jsm/loaders/BVHLoader.js";

const text = readFileSync(process.argv[2], "utf8");
const result = new BVHLoader().parse(text);
const bones = result.skeleton.bones.map((b) => b.name).filter((n) => !n.endsWith("_end") && n !== "ENDSITE");
const position = result.clip.tracks.find((t) => t.name.endsWith(".position"));
const quaternions = result.clip.tracks.filter((t) => t.name.endsWith(".quaternion"));
console.log(JSON.stringify({
  bones,
  frames: position.times.length,
  rotation_tracks: quaternions.length,
  rotation_frames: Math.min(...quaternions.map((t) => t.times.length)),
  duration: result.clip.duration,
  hips_first: Array.from(position.values.slice(0, 3)),
}));
