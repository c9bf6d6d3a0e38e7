// Top-down 2D view of the scene on a canvas: bounds, obstacles, named locations, the plan's
// path (segment by segment, the current one brighter), the trail walked so far and the
// character. Seen from +Y: x to the right, z downwards (right-handed, Y towards the viewer).
// With onMoveTarget, each walk's end (the place or target it goes to) has a handle: drag it
// and onMoveTarget(segment, [x, z]) gets where it was dropped (the page edits the plan).

import { drawableObstacles } from "./obstacles.js";

export const SEGMENT_COLOURS = ["#4e9af1", "#f39c4e", "#59c27a", "#d06bd6", "#e8d14b", "#5fd4d0", "#ef6b6b"];

export class View2D {
  constructor(canvas, onMoveTarget = null) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.scene = null;
    this.obstacles = drawableObstacles(null);
    this.plan = null;
    this.margin = 24;
    this.version = 0; // bumped on every change that needs a redraw (the page redraws on change only)
    this.onMoveTarget = onMoveTarget;
    this.editable = false; // handles shown (the page has a result it can edit)
    this.drag = null; // {seg, point: [x, z]} while a handle is dragged
    this._view = null; // the last draw's ground -> canvas mapping
    new ResizeObserver(() => (this.version += 1)).observe(canvas);
    if (onMoveTarget) this._listen();
  }

  /** Locomotion segments' end points: what a drag moves. */
  handles() {
    if (!this.plan || !this.editable) return [];
    return this.plan.segments.filter((s) => s.kind === "locomotion" && s.path.length > 1)
      .map((seg) => ({ seg, point: seg.path[seg.path.length - 1] }));
  }

  /** Canvas pixel (CSS px) of a ground point, or null before the first draw. */
  toCanvas(point) {
    const v = this._view;
    return v ? [v.ox + (point[0] - v.x0) * v.scale, v.oz + (point[1] - v.z0) * v.scale] : null;
  }

  toGround(px, pz) {
    const v = this._view;
    return [v.x0 + (px - v.ox) / v.scale, v.z0 + (pz - v.oz) / v.scale];
  }

  /** Page (client) coordinates of segment `index`'s handle, or null (browser tests drag it). */
  handleClientXY(index) {
    const h = this.handles().find((x) => x.seg.index === index);
    const p = h && this.toCanvas(h.point);
    if (!p) return null;
    const r = this.canvas.getBoundingClientRect();
    return [r.left + p[0], r.top + p[1]];
  }

  _listen() {
    const at = (e) => {
      const r = this.canvas.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };
    this.canvas.addEventListener("pointerdown", (e) => {
      if (!this._view) return;
      const [px, pz] = at(e);
      let best = null;
      for (const h of this.handles()) {
        const [hx, hz] = this.toCanvas(h.point);
        const d = Math.hypot(hx - px, hz - pz);
        if (d <= 10 && (!best || d < best.d)) best = { d, seg: h.seg };
      }
      if (!best) return;
      e.preventDefault();
      this.drag = { seg: best.seg, point: this.toGround(px, pz) };
      this.canvas.setPointerCapture(e.pointerId);
      this.canvas.classList.add("dragging");
      this.version += 1;
    });
    this.canvas.addEventListener("pointermove", (e) => {
      if (!this.drag) return;
      this.drag.point = this.toGround(...at(e));
      this.version += 1;
    });
    const release = (e) => {
      if (!this.drag) return;
      const { seg, point } = this.drag;
      this.drag = null;
      this.canvas.classList.remove("dragging");
      if (this.canvas.hasPointerCapture(e.pointerId)) this.canvas.releasePointerCapture(e.pointerId);
      this.version += 1;
      const end = seg.path[seg.path.length - 1];
      if (Math.hypot(point[0] - end[0], point[1] - end[1]) >= 0.05) {
        this.onMoveTarget(seg, point.map((v) => Math.round(v * 100) / 100));
      }
    };
    this.canvas.addEventListener("pointerup", release);
    this.canvas.addEventListener("pointercancel", release);
  }

  setScene(scene) {
    this.scene = scene;
    this.obstacles = drawableObstacles(scene); // once per scene, not per redraw
    this.version += 1;
  }

  setPlan(plan) {
    this.plan = plan;
    this.version += 1;
  }

  /** The ground rectangle [minX, minZ, maxX, maxZ] to fit: scene bounds, else plan/trail extent. */
  _extent(trail) {
    if (this.scene) {
      const b = this.scene.bounds;
      return [b.min[0], b.min[1], b.max[0], b.max[1]];
    }
    const pts = [];
    for (const s of this.plan ? this.plan.segments : []) pts.push(...s.path);
    for (const p of trail) pts.push([p[0], p[2]]);
    if (!pts.length) return [-5, -5, 5, 5];
    const xs = pts.map((p) => p[0]), zs = pts.map((p) => p[1]);
    return [Math.min(...xs) - 1, Math.min(...zs) - 1, Math.max(...xs) + 1, Math.max(...zs) + 1];
  }

  _fit() {
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    this.ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return [w, h];
  }

  /**
   * Draw everything. state: {trail: [[x,y,z], ...] root positions so far, current: index into
   * trail or -1, heading: degrees or null, segment: current segment index or -1, name: the
   * character's label (a story with several characters), others: the other characters
   * ({name, colour, root, trail, plan}, cast.js)}.
   */
  draw({ trail = [], current = -1, heading = null, segment = -1, name = null, others = [] } = {}) {
    const ctx = this.ctx;
    const [w, h] = this._fit();
    ctx.clearRect(0, 0, w, h);
    const [x0, z0, x1, z1] = this._extent(trail);
    const m = this.margin;
    const scale = Math.max(1e-6, Math.min((w - 2 * m) / (x1 - x0), (h - 2 * m) / (z1 - z0)));
    const ox = (w - scale * (x1 - x0)) / 2, oz = (h - scale * (z1 - z0)) / 2;
    const X = (x) => ox + (x - x0) * scale;
    const Z = (z) => oz + (z - z0) * scale;
    this._view = { x0, z0, ox, oz, scale };

    // ground + bounds, with a 1 m grid
    ctx.fillStyle = "#1d2430";
    ctx.fillRect(X(x0), Z(z0), (x1 - x0) * scale, (z1 - z0) * scale);
    ctx.strokeStyle = "rgba(255,255,255,0.06)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let x = Math.ceil(x0); x <= x1; x++) { ctx.moveTo(X(x), Z(z0)); ctx.lineTo(X(x), Z(z1)); }
    for (let z = Math.ceil(z0); z <= z1; z++) { ctx.moveTo(X(x0), Z(z)); ctx.lineTo(X(x1), Z(z)); }
    ctx.stroke();
    ctx.strokeStyle = "#8a97ab";
    ctx.lineWidth = 1.5;
    ctx.strokeRect(X(x0), Z(z0), (x1 - x0) * scale, (z1 - z0) * scale);
    this._axes(ctx, X(x0) + 6, Z(z0) + 6);

    const scene = this.scene;
    if (scene) {
      ctx.fillStyle = "#4b5563";
      ctx.strokeStyle = "#9aa5b4";
      const obstacles = this.obstacles;
      const outline = (draw) => {
        ctx.beginPath();
        draw();
        ctx.closePath();
        ctx.fill();
        ctx.stroke();
      };
      for (const c of obstacles.circles) outline(() => ctx.arc(X(c.center[0]), Z(c.center[1]), c.radius * scale, 0, 2 * Math.PI));
      for (const points of obstacles.polygons) {
        outline(() => points.forEach((p, i) => (i ? ctx.lineTo(X(p[0]), Z(p[1])) : ctx.moveTo(X(p[0]), Z(p[1])))));
      }
      ctx.font = "12px system-ui, sans-serif";
      for (const loc of scene.locations || []) {
        const px = X(loc.position[0]), pz = Z(loc.position[1]);
        ctx.fillStyle = "#ffd166";
        ctx.beginPath();
        ctx.arc(px, pz, 4, 0, 2 * Math.PI);
        ctx.fill();
        ctx.fillStyle = "#e5e7eb";
        ctx.fillText(loc.name, px + 6, pz - 6);
      }
      if (scene.start) {
        const sx = X(scene.start.position[0]), sz = Z(scene.start.position[1]);
        ctx.strokeStyle = "#9ca3af";
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.arc(sx, sz, 5, 0, 2 * Math.PI);
        ctx.stroke();
        this._arrow(ctx, sx, sz, scene.start.facing, "#9ca3af", 14);
        ctx.fillStyle = "#9ca3af";
        ctx.fillText("start", sx + 8, sz + 4);
      }
    }

    if (this.plan) {
      for (const seg of this.plan.segments) {
        const colour = SEGMENT_COLOURS[seg.index % SEGMENT_COLOURS.length];
        const active = seg.index === segment;
        ctx.strokeStyle = colour;
        ctx.fillStyle = colour;
        ctx.globalAlpha = active ? 1 : 0.55;
        ctx.lineWidth = active ? 4 : 2;
        if (seg.path.length > 1) {
          ctx.beginPath();
          seg.path.forEach((p, i) => (i ? ctx.lineTo(X(p[0]), Z(p[1])) : ctx.moveTo(X(p[0]), Z(p[1]))));
          ctx.stroke();
        } else if (seg.path.length === 1) {
          ctx.beginPath();
          ctx.arc(X(seg.path[0][0]), Z(seg.path[0][1]), active ? 9 : 7, 0, 2 * Math.PI);
          ctx.lineWidth = 2;
          ctx.stroke();
        }
      }
      ctx.globalAlpha = 1;
      ctx.strokeStyle = "#ffffff";
      ctx.lineWidth = 1.5;
      for (const h of this.handles()) {
        const hx = X(h.point[0]), hz = Z(h.point[1]);
        ctx.strokeRect(hx - 5, hz - 5, 10, 10);
      }
      if (this.drag) {
        const d = this.drag, end = d.seg.path[d.seg.path.length - 1];
        ctx.strokeStyle = ctx.fillStyle = "#ffd166";
        ctx.setLineDash([3, 3]);
        ctx.beginPath();
        ctx.moveTo(X(end[0]), Z(end[1]));
        ctx.lineTo(X(d.point[0]), Z(d.point[1]));
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillRect(X(d.point[0]) - 5, Z(d.point[1]) - 5, 10, 10);
      }
    }

    if (trail.length > 1) {
      ctx.strokeStyle = "rgba(255,255,255,0.8)";
      ctx.lineWidth = 1.25;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      const end = current >= 0 ? current + 1 : trail.length;
      for (let i = 0; i < end; i++) {
        const p = trail[i];
        if (i) ctx.lineTo(X(p[0]), Z(p[2]));
        else ctx.moveTo(X(p[0]), Z(p[2]));
      }
      ctx.stroke();
      ctx.setLineDash([]);
    }
    if (current >= 0 && trail[current]) {
      const p = trail[current];
      ctx.fillStyle = "#ff4d6d";
      ctx.beginPath();
      ctx.arc(X(p[0]), Z(p[2]), 6, 0, 2 * Math.PI);
      ctx.fill();
      if (heading !== null) this._arrow(ctx, X(p[0]), Z(p[2]), heading, "#ff4d6d", 16);
      if (name) this._name(ctx, X(p[0]), Z(p[2]), name, "#ff4d6d");
    }
    // the story's other characters (cast.js): their plan faint, the trail dashed, a labelled dot
    for (const o of others) {
      ctx.strokeStyle = ctx.fillStyle = o.colour;
      ctx.globalAlpha = 0.35;
      ctx.lineWidth = 2;
      for (const seg of o.plan ? o.plan.segments : []) {
        if (seg.path.length < 2) continue;
        ctx.beginPath();
        seg.path.forEach((q, i) => (i ? ctx.lineTo(X(q[0]), Z(q[1])) : ctx.moveTo(X(q[0]), Z(q[1]))));
        ctx.stroke();
      }
      ctx.globalAlpha = 0.8;
      ctx.lineWidth = 1.25;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      o.trail.forEach((q, i) => (i ? ctx.lineTo(X(q[0]), Z(q[2])) : ctx.moveTo(X(q[0]), Z(q[2]))));
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.globalAlpha = 1;
      ctx.beginPath();
      ctx.arc(X(o.root[0]), Z(o.root[2]), 6, 0, 2 * Math.PI);
      ctx.fill();
      this._name(ctx, X(o.root[0]), Z(o.root[2]), o.name, o.colour);
    }
  }

  _name(ctx, px, pz, text, colour) {
    ctx.font = "bold 12px system-ui, sans-serif";
    ctx.fillStyle = colour;
    ctx.fillText(text, px + 9, pz + 14);
  }

  _arrow(ctx, px, pz, facingDeg, colour, len) {
    const a = (facingDeg * Math.PI) / 180;
    const dx = Math.sin(a), dz = Math.cos(a); // 0 deg = +Z (down on screen), 90 deg = +X (right)
    ctx.strokeStyle = colour;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(px, pz);
    ctx.lineTo(px + dx * len, pz + dz * len);
    ctx.stroke();
  }

  _axes(ctx, px, pz) {
    ctx.font = "10px system-ui, sans-serif";
    ctx.strokeStyle = ctx.fillStyle = "#8a97ab";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(px, pz); ctx.lineTo(px + 18, pz);
    ctx.moveTo(px, pz); ctx.lineTo(px, pz + 18);
    ctx.stroke();
    ctx.fillText("x", px + 20, pz + 4);
    ctx.fillText("z", px - 3, pz + 28);
  }
}
