// The body as the portal draws it (docs/portal.md, "Live"): ten segments, each a line between
// its two joint points (twenty points, metres, world axes: x forward, y left, z up;
// docs/conventions.md §6), in two views side by side on one canvas: from the front (the player's
// left on the viewer's right) and from their right side (forward to the right), so a forward fold
// shows as well as a raised arm. The live view and the routine editor both draw with it.
'use strict';
window.EmotionBody = (function () {
  function project(canvas, p, view) {
    const w = canvas.width, h = canvas.height, scale = h / 2.4;
    const cx = view === 0 ? w / 4 : (3 * w) / 4;
    return [cx + (view === 0 ? p[1] : p[0]) * scale, h - 0.08 * h - p[2] * scale];
  }
  // colourOf(s): the stroke of segment s (0..9, docs/conventions.md §1's order).
  function draw(g, points, colourOf, width) {
    if (!points) return;
    g.lineWidth = width;
    g.lineCap = 'round';
    for (let view = 0; view < 2; view++) {
      for (let s = 0; s < 10; s++) {
        const a = project(g.canvas, points[2 * s], view), b = project(g.canvas, points[2 * s + 1], view);
        g.strokeStyle = colourOf(s);
        g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
      }
    }
  }
  return { draw };
})();
