// The camera view: the live frame (hair mask already tinted on it by the bridge), the planned path,
// the comb animated along the preview, the arm's progress, and a keyboard cursor.
// Everything is drawn in the frame's own pixels (the canvas is sized to the frame), so a click's
// position maps to one image pixel whatever size the canvas is shown at.

const PATH_INK = "#ffb000";   // amber path over a dark outline: visible on every hair colour
const OUTLINE = "#000000";
const HEAD_INK = "#40c8ff";   // the head estimate: not the path's amber, not the cursor's white
const REGION_FILL = "rgba(60, 220, 120, 0.22)";  // the can-start region: light, so the hair stays visible
const REGION_EDGE = "#3cdc78";
const CURSOR_STEP = 8;        // pixels per arrow key press; Shift moves 4x as far

export class CameraView {
  constructor(canvas, onPick) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.onPick = onPick;       // (x, y, frameSeq) in image pixels
    this.bitmap = null;
    this.header = null;         // of the frame shown: {seq, w, h, mask, hair}
    this.path = null;           // [[x, y], ...] planner path
    this.comb = null;           // [[x, y], ...] projected comb poses
    this.combDuration = 0;
    this.previewSince = 0;
    this.armComb = null;        // [x, y] where the arm's comb is while it runs the stroke
    this.head = null;           // [x, y] the head estimate's centre, when the head is tracked
    this.region = null;         // {cell_px, ok: [[x, y], ...]} the cells where a stroke can start
    this.request = null;        // {x, y} the picked start
    this.cursor = null;         // keyboard cursor, image pixels
    this.scanLine = null;       // {axis: "y" | "x", value, fixed} drawn by switch scanning
    this.keyed = false;         // the last input was a key press (shows the cursor)
    this.dirty = true;
    this.onDrawn = null;        // called after a frame that showed new content
    canvas.addEventListener("click", (e) => this.clicked(e));
    canvas.addEventListener("keydown", (e) => this.key(e));
    canvas.addEventListener("focus", () => { this.cursor = this.cursor || this.startCursor(); this.dirty = true; });
    canvas.addEventListener("blur", () => { this.keyed = false; this.dirty = true; });
    requestAnimationFrame((t) => this.draw(t));
  }

  async showFrame(header, jpegBlob) {
    const bitmap = await createImageBitmap(jpegBlob);
    if (this.bitmap) this.bitmap.close();
    this.bitmap = bitmap;
    this.header = header;
    if (this.canvas.width !== header.w || this.canvas.height !== header.h) {
      this.canvas.width = header.w;
      this.canvas.height = header.h;
    }
    this.dirty = true;
  }

  setHead(px) {
    if (JSON.stringify(px) === JSON.stringify(this.head)) return;
    this.head = px;
    this.dirty = true;
  }

  setRegion(region) {
    this.region = region;
    this.dirty = true;
  }

  setPlan(path, comb, durationS, armComb, request) {
    // The same objects until the next session (or, while a stroke runs, arm) message: nothing to redraw.
    if (path === this.path && comb === this.comb && armComb === this.armComb && request === this.request) return;
    const previewChanged = comb !== this.comb && JSON.stringify(comb) !== JSON.stringify(this.comb);
    this.path = path;
    this.comb = comb;
    this.combDuration = durationS || 0;
    if (previewChanged) this.previewSince = performance.now();
    this.armComb = armComb;
    this.request = request;
    this.dirty = true;
  }

  startCursor() {
    const hair = this.header && this.header.hair;
    if (hair) return {x: hair.point[0], y: hair.point[1]};
    return {x: this.canvas.width / 2, y: this.canvas.height / 2};
  }

  toPixel(clientX, clientY) {
    // The content box: a border, if the style ever adds one, is not part of the image.
    const c = this.canvas, r = c.getBoundingClientRect();
    return {x: (clientX - r.left - c.clientLeft) * c.width / c.clientWidth, y: (clientY - r.top - c.clientTop) * c.height / c.clientHeight};
  }

  clicked(e) {
    this.keyed = false;
    const p = this.toPixel(e.clientX, e.clientY);
    this.cursor = {x: p.x, y: p.y};
    this.pick(p.x, p.y);
  }

  pick(x, y) {
    if (!this.header) return;
    const px = Math.min(Math.max(x, 0), this.canvas.width - 1), py = Math.min(Math.max(y, 0), this.canvas.height - 1);
    this.onPick(px, py, this.header.seq);
  }

  key(e) {
    const step = e.shiftKey ? CURSOR_STEP * 4 : CURSOR_STEP;
    const moves = {ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step]};
    this.keyed = true;
    if (moves[e.key]) {
      this.cursor = this.cursor || this.startCursor();
      this.cursor.x = Math.min(Math.max(this.cursor.x + moves[e.key][0], 0), this.canvas.width - 1);
      this.cursor.y = Math.min(Math.max(this.cursor.y + moves[e.key][1], 0), this.canvas.height - 1);
      this.dirty = true;
      e.preventDefault();
    } else if (e.key === "Enter") {
      this.cursor = this.cursor || this.startCursor();
      this.pick(this.cursor.x, this.cursor.y);
      e.preventDefault();
    }
  }

  draw(t) {
    requestAnimationFrame((t2) => this.draw(t2));
    const animating = this.comb && this.comb.length > 1 && !this.armComb;
    if (!this.dirty && !animating) return;
    this.dirty = false;
    const ctx = this.ctx;
    if (this.bitmap) ctx.drawImage(this.bitmap, 0, 0);
    else { ctx.fillStyle = "#000"; ctx.fillRect(0, 0, this.canvas.width, this.canvas.height); }
    if (this.region) this.regionCells(this.region);
    if (this.path) this.polyline(this.path, PATH_INK, 4);
    if (this.comb && this.comb.length > 1) {
      if (this.armComb) {  // running: the comb where the arm has it, heading along the nearest stretch
        this.combAt(this.comb, this.nearestFraction(this.comb, this.armComb), this.armComb);
      } else {  // the preview: the comb goes along the stroke at its real pace, again and again
        const period = Math.max(this.combDuration, 1) * 1000 + 800;
        this.combAt(this.comb, Math.min(((t - this.previewSince) % period) / (period - 800), 1));
      }
    }
    if (this.request) this.ring(this.request.x, this.request.y, 9, PATH_INK);
    if (this.head) this.ring(this.head[0], this.head[1], 6, HEAD_INK);  // the head estimate's centre
    // The cursor is for the keyboard: shown when focus came by keyboard, not over a mouse click's path.
    if (this.cursor && (this.canvas.matches(":focus-visible") || this.keyed)) this.crosshair(this.cursor.x, this.cursor.y);
    if (this.scanLine) this.scanGuide(this.scanLine);
    if (this.onDrawn) this.onDrawn();
  }

  regionCells({cell_px: c, ok}) {
    // Filled lightly, with a dashed edge: the region reads without relying on colour alone.
    const ctx = this.ctx;
    ctx.fillStyle = REGION_FILL;
    for (const [x, y] of ok) ctx.fillRect(x, y, c, c);
    ctx.save();
    ctx.strokeStyle = REGION_EDGE; ctx.lineWidth = 1; ctx.setLineDash([3, 3]);
    const inside = new Set(ok.map(([x, y]) => `${x},${y}`));
    ctx.beginPath();
    for (const [x, y] of ok) {  // only the region's outline: the sides no neighbour shares
      if (!inside.has(`${x},${y - c}`)) { ctx.moveTo(x, y); ctx.lineTo(x + c, y); }
      if (!inside.has(`${x},${y + c}`)) { ctx.moveTo(x, y + c); ctx.lineTo(x + c, y + c); }
      if (!inside.has(`${x - c},${y}`)) { ctx.moveTo(x, y); ctx.lineTo(x, y + c); }
      if (!inside.has(`${x + c},${y}`)) { ctx.moveTo(x + c, y); ctx.lineTo(x + c, y + c); }
    }
    ctx.stroke();
    ctx.restore();
  }

  polyline(points, ink, width) {
    const ctx = this.ctx;
    ctx.lineJoin = "round"; ctx.lineCap = "round";
    for (const [style, w] of [[OUTLINE, width + 4], [ink, width]]) {
      ctx.strokeStyle = style; ctx.lineWidth = w;
      ctx.beginPath();
      points.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.stroke();
    }
  }

  nearestFraction(points, [x, y]) {
    let best = 0, bestD = Infinity;
    points.forEach(([px, py], i) => { const d = Math.hypot(px - x, py - y); if (d < bestD) { bestD = d; best = i; } });
    return best / (points.length - 1);
  }

  combAt(points, f, at = null) {
    // Heading (and, unless `at` is given, position) at fraction f of the polyline's length.
    const lengths = [0];
    for (let i = 1; i < points.length; i++) {
      lengths.push(lengths[i - 1] + Math.hypot(points[i][0] - points[i - 1][0], points[i][1] - points[i - 1][1]));
    }
    const goal = f * lengths[lengths.length - 1];
    let i = 1;
    while (i < points.length - 1 && lengths[i] < goal) i++;
    const [x0, y0] = points[i - 1], [x1, y1] = points[i];
    const seg = Math.max(lengths[i] - lengths[i - 1], 1e-6), u = Math.min(Math.max((goal - lengths[i - 1]) / seg, 0), 1);
    const ctx = this.ctx;
    ctx.save();
    ctx.translate(at ? at[0] : x0 + u * (x1 - x0), at ? at[1] : y0 + u * (y1 - y0));
    ctx.rotate(Math.atan2(y1 - y0, x1 - x0));
    ctx.fillStyle = "#ffffff"; ctx.strokeStyle = OUTLINE; ctx.lineWidth = 2;
    ctx.fillRect(-5, -22, 10, 44); ctx.strokeRect(-5, -22, 10, 44);  // the comb's spine, across the stroke
    for (let k = -18; k <= 18; k += 6) { ctx.beginPath(); ctx.moveTo(5, k); ctx.lineTo(14, k); ctx.stroke(); }
    ctx.restore();
  }

  ring(x, y, r, ink) {
    const ctx = this.ctx;
    for (const [style, w] of [[OUTLINE, 6], [ink, 3]]) {
      ctx.strokeStyle = style; ctx.lineWidth = w;
      ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.stroke();
    }
  }

  crosshair(x, y) {
    const ctx = this.ctx;
    for (const [style, w] of [[OUTLINE, 6], ["#ffffff", 3]]) {
      ctx.strokeStyle = style; ctx.lineWidth = w;
      ctx.beginPath();
      ctx.moveTo(x - 22, y); ctx.lineTo(x - 7, y); ctx.moveTo(x + 7, y); ctx.lineTo(x + 22, y);
      ctx.moveTo(x, y - 22); ctx.lineTo(x, y - 7); ctx.moveTo(x, y + 7); ctx.lineTo(x, y + 22);
      ctx.stroke();
    }
  }

  scanGuide(line) {
    const ctx = this.ctx, w = this.canvas.width, h = this.canvas.height;
    for (const [style, lw] of [[OUTLINE, 8], ["#ffffff", 4]]) {
      ctx.strokeStyle = style; ctx.lineWidth = lw;
      ctx.beginPath();
      if (line.fixedY !== undefined) { ctx.moveTo(0, line.fixedY); ctx.lineTo(w, line.fixedY); }
      if (line.axis === "y") { ctx.moveTo(0, line.value); ctx.lineTo(w, line.value); }
      else { ctx.moveTo(line.value, 0); ctx.lineTo(line.value, h); }
      ctx.stroke();
    }
  }
}
