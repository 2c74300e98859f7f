// Single-switch scanning: the page steps a highlight through the choices on its own, and one switch
// (a key press of Space or Enter, which is what switch interfaces send) selects the highlighted one.
// Choosing the camera view starts a row scan then a column scan over the hair, and picks that point.
// STOP is the first choice of every cycle; while a stroke runs it is the only one, so any press stops.

const POINT_STEPS = 12;  // lines per axis across the hair's box

export class Scanner {
  constructor(view, choices) {
    this.view = view;          // CameraView
    this.choices = choices;    // () => [elements], in scan order, only those usable now
    this.interval = 1.5;       // s per step
    this.on = false;
    this.mode = "choices";     // "choices" | "rows" | "cols"
    this.index = -1;
    this.steps = 0;
    this.timer = null;
    this.current = null;
  }

  enable(on) {
    this.on = on;
    this.reset();
    if (on) this.timer = setInterval(() => this.step(), this.interval * 1000);
  }

  setInterval(seconds) {
    this.interval = seconds;
    if (this.on) this.enable(true);
  }

  reset() {
    clearInterval(this.timer);
    this.timer = null;
    this.mode = "choices";
    this.index = -1;
    this.highlight(null);
    this.view.scanLine = null;
    this.view.dirty = true;
  }

  highlight(el) {
    if (this.current) this.current.classList.remove("scan-highlight");
    this.current = el;
    if (el) { el.classList.add("scan-highlight"); el.scrollIntoView({block: "nearest"}); }
  }

  box() {
    const hair = this.view.header && this.view.header.hair;
    const [x, y, w, h] = hair ? hair.box : [0, 0, this.view.canvas.width, this.view.canvas.height];
    return {x, y, w, h};
  }

  step() {
    if (this.mode === "choices") {
      const list = this.choices();
      this.index = (this.index + 1) % list.length;
      this.highlight(list[this.index]);
      return;
    }
    const b = this.box(), n = this.steps++ % POINT_STEPS;
    if (this.steps > 2 * POINT_STEPS) { this.reset(); this.enable(true); return; }  // no press: back to the choices
    const line = this.view.scanLine;
    if (this.mode === "rows") line.value = b.y + (n + 0.5) * b.h / POINT_STEPS;
    else line.value = b.x + (n + 0.5) * b.w / POINT_STEPS;
    this.view.dirty = true;
  }

  press() {
    if (this.mode === "choices") {
      const el = this.current;
      if (!el || !this.choices().includes(el)) return;
      if (el === this.view.canvas) {
        this.highlight(el);
        this.mode = "rows"; this.steps = 0;
        this.view.scanLine = {axis: "y", value: this.box().y};
        this.step();
      } else {
        el.click();
      }
    } else if (this.mode === "rows") {
      const y = this.view.scanLine.value;
      this.mode = "cols"; this.steps = 0;
      this.view.scanLine = {axis: "x", value: this.box().x, fixedY: y};
      this.step();
    } else {
      const {value: x, fixedY: y} = this.view.scanLine;
      this.reset();
      this.view.pick(x, y);
      this.enable(true);
    }
    this.view.dirty = true;
  }
}
