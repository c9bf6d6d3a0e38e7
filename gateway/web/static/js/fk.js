// Forward kinematics for the player, in plain JS (no three.js needed, so the 2D view and the
// tests work without WebGL).
//
// Conventions (motioncore): metres, Y up, right-handed; quaternions (w, x, y, z), unit, real part
// first; rotations are local to the parent joint; joint 0 is the root and parents precede
// children. A skeleton here is
//   {names: [J], parents: [J] (-1 for the root), offsets: Float64Array(J*3) rest offsets in the
//    parent's frame, endSites: [{joint, offset: [3]}]}.

/** Hamilton product a*b of two quaternions stored at a[ai..ai+3], b[bi..bi+3] into out[oi..]. */
export function quatMulInto(out, oi, a, ai, b, bi) {
  const aw = a[ai], ax = a[ai + 1], ay = a[ai + 2], az = a[ai + 3];
  const bw = b[bi], bx = b[bi + 1], by = b[bi + 2], bz = b[bi + 3];
  out[oi] = aw * bw - ax * bx - ay * by - az * bz;
  out[oi + 1] = aw * bx + ax * bw + ay * bz - az * by;
  out[oi + 2] = aw * by - ax * bz + ay * bw + az * bx;
  out[oi + 3] = aw * bz + ax * by - ay * bx + az * bw;
}

/** Rotate vector v (3 numbers at v[vi..]) by unit quaternion q[qi..]; writes out[oi..oi+2]. */
export function quatRotateInto(out, oi, q, qi, v, vi) {
  const w = q[qi], x = q[qi + 1], y = q[qi + 2], z = q[qi + 3];
  const vx = v[vi], vy = v[vi + 1], vz = v[vi + 2];
  // t = 2 * cross(q.xyz, v); v' = v + w * t + cross(q.xyz, t)
  const tx = 2 * (y * vz - z * vy), ty = 2 * (z * vx - x * vz), tz = 2 * (x * vy - y * vx);
  out[oi] = vx + w * tx + (y * tz - z * ty);
  out[oi + 1] = vy + w * ty + (z * tx - x * tz);
  out[oi + 2] = vz + w * tz + (x * ty - y * tx);
}

/**
 * World positions of every joint, then of every end site.
 * root: [3] world position of joint 0 (metres); rotations: Float32Array(J*4) local quaternions;
 * translations: optional Float32Array(J*3) of local translations replacing the rest offsets
 * (BVH files with position channels on every joint).
 * Returns {positions: Float32Array((J + E) * 3), globalRot: Float32Array(J*4)}.
 */
export function forwardKinematics(skeleton, root, rotations, translations = null) {
  const J = skeleton.parents.length;
  const E = skeleton.endSites.length;
  const positions = new Float32Array((J + E) * 3);
  const globalRot = new Float32Array(J * 4);
  const tmp = new Float64Array(3);
  for (let j = 0; j < J; j++) {
    const p = skeleton.parents[j];
    if (p < 0) {
      globalRot.set(rotations.subarray(j * 4, j * 4 + 4), j * 4);
      positions[j * 3] = root[0];
      positions[j * 3 + 1] = root[1];
      positions[j * 3 + 2] = root[2];
      continue;
    }
    quatMulInto(globalRot, j * 4, globalRot, p * 4, rotations, j * 4);
    const off = translations || skeleton.offsets;
    quatRotateInto(tmp, 0, globalRot, p * 4, off, j * 3);
    positions[j * 3] = positions[p * 3] + tmp[0];
    positions[j * 3 + 1] = positions[p * 3 + 1] + tmp[1];
    positions[j * 3 + 2] = positions[p * 3 + 2] + tmp[2];
  }
  skeleton.endSites.forEach((site, e) => {
    const j = site.joint;
    quatRotateInto(tmp, 0, globalRot, j * 4, site.offset, 0);
    const k = (J + e) * 3;
    positions[k] = positions[j * 3] + tmp[0];
    positions[k + 1] = positions[j * 3 + 1] + tmp[1];
    positions[k + 2] = positions[j * 3 + 2] + tmp[2];
  });
  return { positions, globalRot };
}

/** Bones to draw as [childIndex, parentIndex] pairs over the FK positions (end sites included). */
export function boneList(skeleton) {
  const J = skeleton.parents.length;
  const bones = [];
  for (let j = 0; j < J; j++) if (skeleton.parents[j] >= 0) bones.push([j, skeleton.parents[j]]);
  skeleton.endSites.forEach((site, e) => bones.push([J + e, site.joint]));
  return bones;
}

/** A player skeleton from the wire SkeletonMessage (proto/v1/common.py). */
export function skeletonFromMessage(msg) {
  const J = msg.joint_names.length;
  const offsets = new Float64Array(J * 3);
  msg.offsets_m.forEach((o, j) => offsets.set(o, j * 3));
  const endSites = Object.entries(msg.end_sites_m || {})
    .map(([joint, offset]) => ({ joint: Number(joint), offset }))
    .sort((a, b) => a.joint - b.joint);
  return { names: msg.joint_names.slice(), parents: msg.parents.slice(), offsets, endSites };
}

/** Heading of a global root rotation on the ground: degrees, 0 = +Z, 90 = +X. */
export function headingDeg(globalRot) {
  const out = new Float64Array(3);
  quatRotateInto(out, 0, globalRot, 0, [0, 0, 1], 0);
  return (Math.atan2(out[0], out[2]) * 180) / Math.PI;
}
