// 3D view (three.js from npm, served by the gateway at /vendor/three/): ground grid, obstacles
// (cylinders, extruded polygons), location markers with labels, the plan's path on the ground,
// and the character: its skinned body (character.js, from the gateway's GLB) where the motion's
// joints are the character's, and the skeleton as spheres and bones from the FK positions of
// fk.js (always for other skeletons, e.g. a dropped BVH; on request over the body). A story's
// other characters get the same body, tinted in their colours (a stick figure where it has none).

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { clone as cloneSkinned } from "three/addons/utils/SkeletonUtils.js";
import { Character } from "./character.js";
import { drawableObstacles } from "./obstacles.js";
import { SEGMENT_COLOURS } from "./view2d.js";

const OBSTACLE_HEIGHT_M = 1.2;
const UP = new THREE.Vector3(0, 1, 0);

export class View3D {
  /** Throws if WebGL is not available (the caller keeps the 2D view working then). */
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.appendChild(this.renderer.domElement);
    this.scene3 = new THREE.Scene();
    this.scene3.background = new THREE.Color(0x141a23);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 500);
    this.camera.position.set(6, 6, 10);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0, 0.9, 0);
    this.controls.enableDamping = true;
    this.follow = true;
    this.scene3.add(new THREE.HemisphereLight(0xdde6ff, 0x303030, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(5, 10, 4);
    this.scene3.add(sun);
    this.world = new THREE.Group(); // scene geometry, rebuilt on setScene
    this.pathGroup = new THREE.Group(); // plan path, rebuilt on setPlan
    this.body = new THREE.Group(); // skeleton, rebuilt on setSkeleton
    this.scene3.add(this.world, this.pathGroup, this.body);
    this.jointMeshes = [];
    this.boneMeshes = [];
    this.bones = [];
    this.loaded = null; // character.js loadCharacter() result, or null
    this.character = null; // Character bound to the motion's joints, or null (stick figure only)
    this.showSkeleton = false;
    this.lastRoot = null;
    this.centre = new THREE.Vector3();
    this.dirty = true;
    this.renders = 0;
    this.lastPositions = null;
    this.controls.addEventListener("change", () => (this.dirty = true));
    this._resize();
    new ResizeObserver(() => this._resize()).observe(container);
  }

  _resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = "100%";
    this.renderer.domElement.style.height = "100%";
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  _clear(group) {
    this.dirty = true;
    for (const child of [...group.children]) {
      group.remove(child);
      child.traverse((o) => {
        if (o.geometry) o.geometry.dispose();
        if (o.material) (Array.isArray(o.material) ? o.material : [o.material]).forEach((m) => {
          if (m.map) m.map.dispose();
          m.dispose();
        });
      });
    }
  }

  setScene(scene) {
    this._clear(this.world);
    const b = scene ? scene.bounds : { min: [-5, -5], max: [5, 5] };
    const sx = b.max[0] - b.min[0], sz = b.max[1] - b.min[1];
    const cx = (b.min[0] + b.max[0]) / 2, cz = (b.min[1] + b.max[1]) / 2;
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(sx, sz),
      new THREE.MeshStandardMaterial({ color: 0x27313f, roughness: 1 }));
    ground.rotation.x = -Math.PI / 2;
    ground.position.set(cx, -0.002, cz);
    this.world.add(ground);
    this.world.add(this._grid(b));
    const edge = [[b.min[0], b.min[1]], [b.max[0], b.min[1]], [b.max[0], b.max[1]], [b.min[0], b.max[1]], [b.min[0], b.min[1]]];
    this.world.add(this._groundLine(edge, 0x9aa5b4, 0.01));
    if (!scene) return;
    const obMat = new THREE.MeshStandardMaterial({ color: 0x6b7280, roughness: 0.8 });
    const obstacles = drawableObstacles(scene);
    for (const c of obstacles.circles) {
      const mesh = new THREE.Mesh(new THREE.CylinderGeometry(c.radius, c.radius, OBSTACLE_HEIGHT_M, 32), obMat);
      mesh.position.set(c.center[0], OBSTACLE_HEIGHT_M / 2, c.center[1]);
      this.world.add(mesh);
    }
    for (const points of obstacles.polygons) {
      // Shape in (x, -z); extruding along +Z then rotating -90 deg about X lays it on the ground.
      const shape = new THREE.Shape(points.map((p) => new THREE.Vector2(p[0], -p[1])));
      const mesh = new THREE.Mesh(new THREE.ExtrudeGeometry(shape, { depth: OBSTACLE_HEIGHT_M, bevelEnabled: false }), obMat);
      mesh.rotation.x = -Math.PI / 2;
      this.world.add(mesh);
    }
    const markerMat = new THREE.MeshStandardMaterial({ color: 0xffd166, emissive: 0x4a3b10 });
    for (const loc of scene.locations || []) {
      const marker = new THREE.Mesh(new THREE.CylinderGeometry(0.18, 0.18, 0.03, 24), markerMat);
      marker.position.set(loc.position[0], 0.015, loc.position[1]);
      this.world.add(marker);
      const label = this._label(loc.name);
      label.position.set(loc.position[0], 2.1, loc.position[1]); // above head height
      this.world.add(label);
    }
    this.centre.set(cx, 0, cz);
    this.controls.target.set(cx, 0.9, cz);
    // Overview from the south-east and above, far enough for the bounds to fit the view's width.
    const fit = (Math.max(sx, sz) * 1.3) / Math.min(1, this.camera.aspect);
    const dir = new THREE.Vector3(0.15, 0.75, 0.85).normalize();
    this.camera.position.set(cx + dir.x * fit, dir.y * fit, cz + dir.z * fit);
  }

  setPlan(plan) {
    this._clear(this.pathGroup);
    if (!plan) return;
    for (const seg of plan.segments) {
      const colour = new THREE.Color(SEGMENT_COLOURS[seg.index % SEGMENT_COLOURS.length]);
      if (seg.path.length > 1) {
        this.pathGroup.add(this._groundLine(seg.path, colour, 0.02));
      } else if (seg.path.length === 1) {
        const ring = new THREE.Mesh(new THREE.RingGeometry(0.25, 0.32, 32),
          new THREE.MeshBasicMaterial({ color: colour, side: THREE.DoubleSide }));
        ring.rotation.x = -Math.PI / 2;
        ring.position.set(seg.path[0][0], 0.02, seg.path[0][1]);
        this.pathGroup.add(ring);
      }
    }
  }

  /** The character to draw for motions of its joints (loadCharacter() result; null: none). */
  setCharacter(loaded) {
    if (this.loaded) this.scene3.remove(this.loaded.root);
    this._dropOtherBodies();
    this.loaded = loaded;
    this.character = null;
    if (loaded) {
      loaded.root.visible = false;
      this.scene3.add(loaded.root);
    }
    this.dirty = true;
  }

  /** Draw the skeleton over the body too (it is always drawn when there is no body). */
  setShowSkeleton(show) {
    this.showSkeleton = !!show;
    this.dirty = true;
    this.lastPositions = null;
  }

  get bodyShown() {
    return !!(this.character && this.loaded && this.loaded.root.visible);
  }

  /** Build joint spheres and bone cylinders; bones: [[child, parent], ...] over FK positions;
   * names: the motion's joint names (the body is drawn when the character has exactly them). */
  setSkeleton(npoints, bones, names = null) {
    this.character = null;
    this.characterNames = names;
    this._dropOtherBodies();
    if (this.loaded && names) {
      try {
        this.character = new Character(this.loaded, names);
      } catch (err) {
        console.info(`storymotion: skeleton view only (${err.message})`);
      }
    }
    if (this.loaded) this.loaded.root.visible = false;
    this._clear(this.body);
    this.bones = bones;
    const jointGeo = new THREE.SphereGeometry(0.035, 12, 8);
    const jointMat = new THREE.MeshStandardMaterial({ color: 0xff4d6d });
    const boneGeo = new THREE.CylinderGeometry(0.022, 0.022, 1, 8);
    const boneMat = new THREE.MeshStandardMaterial({ color: 0xf1f5f9 });
    this.jointMeshes = [];
    for (let i = 0; i < npoints; i++) {
      const m = new THREE.Mesh(jointGeo, jointMat);
      this.body.add(m);
      this.jointMeshes.push(m);
    }
    this.boneMeshes = bones.map(() => {
      const m = new THREE.Mesh(boneGeo, boneMat);
      this.body.add(m);
      return m;
    });
    this.body.visible = false;
    this.lastRoot = null;
    this.snapCamera = true; // first pose of a new motion: bring the camera near the character
  }

  /** Pose the skeleton from FK positions (Float32Array(npoints*3)) and the body from the frame
   * ({root, rotations}); null hides them. */
  setPose(positions, frame = null) {
    if (positions === this.lastPositions) return; // same frame (FK results are cached per frame)
    this.lastPositions = positions;
    this.dirty = true;
    if (!positions) {
      this.body.visible = false;
      if (this.loaded) this.loaded.root.visible = false;
      return;
    }
    const drawBody = !!(this.character && frame);
    if (drawBody) this.character.pose(frame);
    if (this.loaded) this.loaded.root.visible = drawBody;
    this.body.visible = !drawBody || this.showSkeleton;
    this.jointMeshes.forEach((m, i) => m.position.set(positions[i * 3], positions[i * 3 + 1], positions[i * 3 + 2]));
    const a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3();
    this.bones.forEach(([c, p], k) => {
      a.fromArray(positions, c * 3);
      b.fromArray(positions, p * 3);
      d.subVectors(a, b);
      const len = d.length();
      const m = this.boneMeshes[k];
      m.position.addVectors(a, b).multiplyScalar(0.5);
      m.scale.set(1, Math.max(len, 1e-4), 1);
      if (len > 1e-6) m.quaternion.setFromUnitVectors(UP, d.divideScalar(len));
    });
    const root = new THREE.Vector3(positions[0], positions[1], positions[2]);
    if (this.follow && this.snapCamera) {
      // From outside, looking past the character towards the middle of the scene.
      const dir = root.clone().sub(this.centre);
      dir.y = 0;
      if (dir.lengthSq() < 1e-6) dir.set(0, 0, -1);
      dir.normalize().applyAxisAngle(UP, 0.45).setLength(5.5);
      this.controls.target.set(root.x, 0.9, root.z);
      this.camera.position.set(root.x + dir.x, 3.2, root.z + dir.z);
    } else if (this.follow && this.lastRoot) {
      const delta = root.clone().sub(this.lastRoot);
      delta.y = 0;
      this.camera.position.add(delta);
      this.controls.target.add(delta);
    }
    this.lastRoot = root;
    this.snapCamera = false;
  }

  /** The story's other characters (cast.js others()): each in the main character's body, tinted
   * in its colour and posed from its frames (a stick figure in its colour where the body does not
   * fit its joints), with its name over its head; the main character's name over the main one. */
  setOthers(others, mainName = null, mainRoot = null) {
    if (!this.othersGroup) {
      this.othersGroup = new THREE.Group();
      this.scene3.add(this.othersGroup);
      this.otherFigures = new Map(); // name -> {lines, label, body: {root, character} | null | undefined}
    }
    const seen = new Set();
    for (const o of others) {
      if (!o.positions) continue;
      seen.add(o.name);
      let fig = this.otherFigures.get(o.name);
      if (!fig) {
        const geo = new THREE.BufferGeometry();
        geo.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(o.bones.length * 6), 3));
        const lines = new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color: new THREE.Color(o.colour) }));
        const label = this._label(o.name);
        fig = { lines, label, body: undefined };
        this.otherFigures.set(o.name, fig);
        this.othersGroup.add(lines, label);
      }
      if (fig.body === undefined) fig.body = this._otherBody(o.colour);
      const bodied = !!(fig.body && o.frame);
      if (bodied) fig.body.character.pose(o.frame);
      if (fig.body) fig.body.root.visible = bodied;
      fig.lines.visible = !bodied || this.showSkeleton;
      const attr = fig.lines.geometry.getAttribute("position");
      o.bones.forEach(([c, p], k) => {
        attr.setXYZ(2 * k, o.positions[c * 3], o.positions[c * 3 + 1], o.positions[c * 3 + 2]);
        attr.setXYZ(2 * k + 1, o.positions[p * 3], o.positions[p * 3 + 1], o.positions[p * 3 + 2]);
      });
      attr.needsUpdate = true;
      fig.lines.geometry.computeBoundingSphere();
      fig.label.position.set(o.root[0], o.root[1] + 1.0, o.root[2]);
    }
    for (const [name, fig] of this.otherFigures) {
      if (seen.has(name)) continue;
      fig.lines.visible = fig.label.visible = false;
      if (fig.body) fig.body.root.visible = false;
    }
    for (const name of seen) this.otherFigures.get(name).label.visible = true;
    if (mainName && mainRoot) {
      if (!this.mainLabel || this.mainLabel.userData.name !== mainName) {
        if (this.mainLabel) this.othersGroup.remove(this.mainLabel);
        this.mainLabel = this._label(mainName);
        this.mainLabel.userData.name = mainName;
        this.othersGroup.add(this.mainLabel);
      }
      this.mainLabel.position.set(mainRoot[0], mainRoot[1] + 1.0, mainRoot[2]);
    } else if (this.mainLabel) {
      this.mainLabel.visible = false;
    }
    if (this.mainLabel && mainName) this.mainLabel.visible = true;
    this.dirty = true;
  }

  /** A copy of the main character's body in `colour`, bound to the motion's joints; null where
   * there is no body or it does not fit them (the stick figure is drawn then). */
  _otherBody(colour) {
    if (!this.loaded || !this.characterNames) return null;
    try {
      const root = cloneSkinned(this.loaded.root);
      let mesh = null;
      root.traverse((o) => {
        if (o.isSkinnedMesh && !mesh) mesh = o;
      });
      if (!mesh) return null;
      mesh.frustumCulled = false;
      const tint = new THREE.Color(colour);
      mesh.material = (Array.isArray(mesh.material) ? mesh.material : [mesh.material]).map((m) => {
        const c = m.clone();
        if (c.color) c.color.copy(tint);
        return c;
      });
      if (mesh.material.length === 1) mesh.material = mesh.material[0];
      const character = new Character({ root, mesh, bones: new Map(mesh.skeleton.bones.map((b) => [b.name, b])) },
        this.characterNames);
      root.visible = false;
      this.othersGroup.add(root);
      return { root, character };
    } catch (err) {
      console.info(`storymotion: the other characters as stick figures (${err.message})`);
      return null;
    }
  }

  _dropOtherBodies() {
    if (!this.otherFigures) return;
    for (const fig of this.otherFigures.values()) {
      if (fig.body) {
        this.othersGroup.remove(fig.body.root);
        const mats = Array.isArray(fig.body.character.loaded.mesh.material)
          ? fig.body.character.loaded.mesh.material : [fig.body.character.loaded.mesh.material];
        mats.forEach((m) => m.dispose());
      }
      fig.body = undefined; // made again for the next skeleton or body
    }
    this.dirty = true;
  }

  /** What the other characters are drawn as: {name: {body, visible, joints}} (joints: the body's
   * bone world positions, flat, or null; tests compare them with the frames). */
  othersDrawn() {
    const out = {};
    for (const [name, fig] of this.otherFigures || []) {
      const body = !!(fig.body && fig.body.root.visible);
      out[name] = { body, visible: body || fig.lines.visible, joints: body ? fig.body.character.jointPositions() : null };
    }
    return out;
  }

  /** "follow" keeps the camera's offset to the character; "orbit" leaves it where the user put it. */
  setCameraMode(mode) {
    this.follow = mode === "follow";
    this.dirty = true;
    if (this.follow && this.lastRoot) {
      const offset = this.camera.position.clone().sub(this.controls.target);
      this.controls.target.set(this.lastRoot.x, 0.9, this.lastRoot.z);
      if (offset.length() > 12) offset.setLength(6);
      this.camera.position.copy(this.controls.target).add(offset);
    }
  }

  /** Draw if anything changed (pose, camera, scene); software WebGL is costly, idle frames free. */
  render() {
    const moved = this.controls.update();
    if (!moved && !this.dirty) return false;
    this.renderer.render(this.scene3, this.camera);
    this.dirty = false;
    this.renders += 1;
    return true;
  }

  /** 1 m grid lines over the bounds (a GridHelper is square; scenes need not be). */
  _grid(b) {
    const pts = [];
    for (let x = Math.ceil(b.min[0]); x <= b.max[0]; x++) pts.push(x, 0, b.min[1], x, 0, b.max[1]);
    for (let z = Math.ceil(b.min[1]); z <= b.max[1]; z++) pts.push(b.min[0], 0, z, b.max[0], 0, z);
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.Float32BufferAttribute(pts, 3));
    return new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color: 0x46546a }));
  }

  _groundLine(points, colour, y) {
    const geo = new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(p[0], y, p[1])));
    return new THREE.Line(geo, new THREE.LineBasicMaterial({ color: colour }));
  }

  _label(text) {
    const canvas = document.createElement("canvas");
    const ctx = canvas.getContext("2d");
    ctx.font = "28px system-ui, sans-serif";
    canvas.width = Math.ceil(ctx.measureText(text).width) + 16;
    canvas.height = 40;
    ctx.font = "28px system-ui, sans-serif";
    ctx.fillStyle = "rgba(0,0,0,0.55)";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#ffe7a3";
    ctx.fillText(text, 8, 29);
    const tex = new THREE.CanvasTexture(canvas);
    tex.colorSpace = THREE.SRGBColorSpace;
    // Constant size on screen (no size attenuation): readable in the overview and close up.
    const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, sizeAttenuation: false }));
    sprite.scale.set((canvas.width / canvas.height) * 0.026, 0.026, 1);
    return sprite;
  }
}
