// The Teach mode's mask editor: the captured frame with its hair mask tinted over it, a brush that
// adds hair and one that removes it (mouse, touch or pen; or the keyboard: arrows move the brush,
// Space puts it down and lifts it), undo, and the mask in and out as PNG data URLs (white = hair).

const TINT = [0, 200, 255], TINT_ALPHA = 0.45;
const UNDO_DEPTH = 40;

export class MaskEditor {
  constructor(canvas, onChange) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.onChange = onChange || (() => {});
    this.frameId = null;
    this.w = canvas.width; this.h = canvas.height;
    this.bits = null;          // Uint8Array w*h, 1 = hair
    this.image = null;         // the frame, as drawn
    this.undoStack = [];
    this.tool = "add";         // "add" | "remove"
    this.radius = 14;
    this.cursor = {x: this.w / 2, y: this.h / 2};
    this.penDown = false;      // a stroke in progress (pointer held, or Space pressed)
    this.strokes = 0;          // brush strokes since the frame was loaded (the browser test counts them)
    this.dirty = false;        // painted since loaded or saved
    this.version = 0;          // counts loads and suggestions (the browser tests wait on it)
    this._last = null;
    this._bindPointer();
    this._bindKeys();
  }

  async load(frameId, rgbUrl, maskUrl) {
    const [image, mask] = await Promise.all([loadImage(rgbUrl), loadImage(maskUrl)]);
    this.frameId = frameId;
    this.w = this.canvas.width = image.naturalWidth;
    this.h = this.canvas.height = image.naturalHeight;
    this.image = image;
    this.bits = bitsOf(mask, this.w, this.h);
    this.undoStack = [];
    this.strokes = 0;
    this.dirty = false;
    this.cursor = {x: this.w / 2, y: this.h / 2};
    this.version++;
    this.draw();
    this.onChange();
  }

  async replaceMask(maskUrl) {   // a suggestion: undoable like a stroke
    if (!this.bits) return;
    const mask = await loadImage(maskUrl);
    this._pushUndo();
    this.bits = bitsOf(mask, this.w, this.h);
    this.dirty = true;
    this.version++;
    this.draw();
    this.onChange();
  }

  maskPng() {
    const c = document.createElement("canvas");
    c.width = this.w; c.height = this.h;
    const g = c.getContext("2d"), data = g.createImageData(this.w, this.h), px = data.data;
    for (let i = 0; i < this.bits.length; i++) {
      const v = this.bits[i] ? 255 : 0;
      px[4 * i] = px[4 * i + 1] = px[4 * i + 2] = v; px[4 * i + 3] = 255;
    }
    g.putImageData(data, 0, 0);
    return c.toDataURL("image/png");
  }

  undo() {
    if (!this.undoStack.length) return false;
    this.bits = this.undoStack.pop();
    this.dirty = true;
    this.draw();
    this.onChange();
    return true;
  }

  canUndo() { return this.undoStack.length > 0; }

  setTool(tool) { this.tool = tool === "remove" ? "remove" : "add"; this.draw(); this.onChange(); }

  setRadius(r) { this.radius = Math.max(2, Math.min(80, r)); this.draw(); this.onChange(); }

  // --- strokes -------------------------------------------------------------------------------

  begin(x, y) {
    if (!this.bits) return;
    this._pushUndo();
    this.penDown = true;
    this._last = {x, y};
    this._paint(x, y, x, y);
  }

  moveTo(x, y) {
    this.cursor = {x, y};
    if (this.penDown && this._last) {
      this._paint(this._last.x, this._last.y, x, y);
      this._last = {x, y};
    } else {
      this.draw();
    }
  }

  end() {
    if (!this.penDown) return;
    this.penDown = false;
    this._last = null;
    this.strokes++;
    this.onChange();
  }

  _pushUndo() {
    this.undoStack.push(this.bits.slice());
    if (this.undoStack.length > UNDO_DEPTH) this.undoStack.shift();
  }

  _paint(x0, y0, x1, y1) {
    const r = this.radius, value = this.tool === "add" ? 1 : 0;
    const steps = Math.max(1, Math.ceil(Math.hypot(x1 - x0, y1 - y0) / Math.max(1, r / 3)));
    for (let s = 0; s <= steps; s++) {
      const cx = x0 + (x1 - x0) * s / steps, cy = y0 + (y1 - y0) * s / steps;
      const ya = Math.max(0, Math.floor(cy - r)), yb = Math.min(this.h - 1, Math.ceil(cy + r));
      for (let y = ya; y <= yb; y++) {
        const half = Math.sqrt(Math.max(0, r * r - (y - cy) * (y - cy)));
        const xa = Math.max(0, Math.ceil(cx - half)), xb = Math.min(this.w - 1, Math.floor(cx + half));
        this.bits.fill(value, y * this.w + xa, y * this.w + xb + 1);
      }
    }
    this.cursor = {x: x1, y: y1};
    this.dirty = true;
    this.draw();
  }

  // --- drawing -------------------------------------------------------------------------------

  draw() {
    const g = this.ctx;
    if (!this.image || !this.bits) {
      g.fillStyle = "#222"; g.fillRect(0, 0, this.canvas.width, this.canvas.height);
      return;
    }
    g.drawImage(this.image, 0, 0);
    const frame = g.getImageData(0, 0, this.w, this.h), px = frame.data;
    for (let i = 0; i < this.bits.length; i++) {
      if (!this.bits[i]) continue;
      const k = 4 * i;
      px[k] = px[k] * (1 - TINT_ALPHA) + TINT[0] * TINT_ALPHA;
      px[k + 1] = px[k + 1] * (1 - TINT_ALPHA) + TINT[1] * TINT_ALPHA;
      px[k + 2] = px[k + 2] * (1 - TINT_ALPHA) + TINT[2] * TINT_ALPHA;
    }
    g.putImageData(frame, 0, 0);
    g.beginPath();
    g.arc(this.cursor.x, this.cursor.y, this.radius, 0, 2 * Math.PI);
    g.lineWidth = 2;
    g.strokeStyle = this.tool === "add" ? "#00e0ff" : "#ff5050";
    g.setLineDash(this.penDown ? [] : [4, 3]);
    g.stroke();
    g.setLineDash([]);
  }

  // --- input ---------------------------------------------------------------------------------

  _pixel(e) {
    const box = this.canvas.getBoundingClientRect();
    return {x: (e.clientX - box.left) * this.w / box.width, y: (e.clientY - box.top) * this.h / box.height};
  }

  _bindPointer() {
    const c = this.canvas;
    c.style.touchAction = "none";   // a finger paints rather than scrolls the page
    c.addEventListener("pointerdown", (e) => {
      if (!this.bits || e.button > 0) return;
      c.setPointerCapture(e.pointerId);
      const p = this._pixel(e);
      this.begin(p.x, p.y);
      e.preventDefault();
    });
    c.addEventListener("pointermove", (e) => { const p = this._pixel(e); this.moveTo(p.x, p.y); });
    const finish = () => this.end();
    c.addEventListener("pointerup", finish);
    c.addEventListener("pointercancel", finish);
  }

  _bindKeys() {
    this.canvas.addEventListener("keydown", (e) => {
      if (!this.bits) return;
      const step = e.shiftKey ? 24 : 4;
      const moves = {ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step]};
      let handled = true;
      if (moves[e.key]) {
        const [dx, dy] = moves[e.key];
        this.moveTo(clamp(this.cursor.x + dx, 0, this.w - 1), clamp(this.cursor.y + dy, 0, this.h - 1));
      } else if (e.key === " ") {
        if (this.penDown) this.end(); else this.begin(this.cursor.x, this.cursor.y);
      } else if (e.key === "a" || e.key === "A") this.setTool("add");
      else if (e.key === "r" || e.key === "R") this.setTool("remove");
      else if (e.key === "[") this.setRadius(this.radius - 2);
      else if (e.key === "]") this.setRadius(this.radius + 2);
      else if ((e.ctrlKey || e.metaKey) && (e.key === "z" || e.key === "Z")) this.undo();
      else handled = false;
      if (handled) { e.preventDefault(); e.stopPropagation(); }
    });
  }
}

function clamp(v, lo, hi) { return Math.max(lo, Math.min(hi, v)); }

export function loadImage(url) {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => resolve(img);
    img.onerror = () => reject(new Error("could not read an image the bridge sent"));
    img.src = url;
  });
}

function bitsOf(img, w, h) {
  const c = document.createElement("canvas");
  c.width = w; c.height = h;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0, w, h);
  const px = g.getImageData(0, 0, w, h).data, bits = new Uint8Array(w * h);
  for (let i = 0; i < bits.length; i++) bits[i] = px[4 * i] > 127 ? 1 : 0;
  return bits;
}
