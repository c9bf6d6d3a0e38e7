// The scene's obstacles as the views draw them. The player knows circles and polygons; an
// obstacle of a kind registered on the server since (services/scheduler/domain/obstacles.py)
// is left out of the drawing and named in `undrawn`, so one unknown kind cannot stop the view.

/** {circles: [{center, radius}], polygons: [[[x, z], ...]], undrawn: [kind, ...]} of a scene. */
export function drawableObstacles(scene) {
  const out = { circles: [], polygons: [], undrawn: [] };
  for (const ob of (scene && scene.obstacles) || []) {
    if (ob && ob.kind === "circle" && Array.isArray(ob.center) && typeof ob.radius === "number") {
      out.circles.push({ center: ob.center, radius: ob.radius });
    } else if (ob && ob.kind === "polygon" && Array.isArray(ob.points) && ob.points.length >= 3) {
      out.polygons.push(ob.points);
    } else {
      const kind = ob && typeof ob.kind === "string" ? ob.kind : "(no kind)";
      if (!out.undrawn.includes(kind)) out.undrawn.push(kind);
    }
  }
  return out;
}
