// The Teach mode's panel: capture the frame on show, correct its mask (MaskEditor), save, train in
// the background with progress and cancel, see the frame kept out before and after, keep or restore.
import {MaskEditor, loadImage} from "./teach.js";

const $ = (id) => document.getElementById(id);

export class TeachPanel {
  constructor(send, currentFrameSeq) {
    this.send = send;
    this.currentFrameSeq = currentFrameSeq;
    this.state = null;
    this.editor = new MaskEditor($("teach-canvas"), () => this.render());
    this.pending = null;   // the request id of a capture or suggestion this page waits for
    this.note = "";
    $("teach-open").addEventListener("click", () => this.open(true));
    $("teach-close").addEventListener("click", () => this.open(false));
    $("teach-capture").addEventListener("click", () => this.capture());
    $("teach-undo").addEventListener("click", () => this.editor.undo());
    $("teach-suggest").addEventListener("click", () => this.request("suggest", true));
    $("teach-save").addEventListener("click", () => this.save());
    $("teach-forget").addEventListener("click", () => this.forget());
    $("teach-train").addEventListener("click", () => this.request("train"));
    $("teach-cancel").addEventListener("click", () => this.request("cancel"));
    $("teach-keep").addEventListener("click", () => this.request("keep"));
    $("teach-restore").addEventListener("click", () => this.request("restore"));
    document.querySelectorAll('input[name="teach-tool"]').forEach((r) => {
      r.addEventListener("change", () => this.editor.setTool(r.value));
    });
    $("teach-size").addEventListener("input", () => this.editor.setRadius(Number($("teach-size").value)));
    window.hairbot.teach = this;   // the browser tests drive and read it
  }

  open(on) {
    $("teach").hidden = !on;
    $("teach-open").setAttribute("aria-expanded", String(on));
    if (on) { $("teach").scrollIntoView({block: "start"}); $("teach-capture").focus(); }
    this.render();
  }

  capture() {
    const seq = this.currentFrameSeq();
    if (seq === null) { this.say("No camera frame on show yet."); return; }
    if (this.editor.dirty && !confirm("The correction on show is not saved. Capture a new frame anyway?")) return;
    this.send({type: "teach", op: "capture", frame_seq: seq});
    this.say("Capturing the frame on show ...");
  }

  save() {
    if (!this.editor.frameId) return;
    this.send({type: "teach", op: "correct", frame_id: this.editor.frameId, mask_png: this.editor.maskPng()});
    this.editor.dirty = false;
    this.render();
  }

  forget() {
    if (!this.editor.frameId) return;
    this.send({type: "teach", op: "forget", frame_id: this.editor.frameId});
    this.editor.frameId = null;
    this.editor.bits = null;
    this.editor.draw();
    this.render();
  }

  request(op, withMask = false) {
    const msg = {type: "teach", op};
    if (withMask) {
      if (!this.editor.frameId) return;
      msg.frame_id = this.editor.frameId;
      msg.mask_png = this.editor.maskPng();
    }
    this.send(msg);
    if (op === "suggest") this.say("Snapping the mask to the image's edges and the depth ...");
  }

  say(text) { this.note = text; this.render(); }

  onState(msg) { this.state = msg.known ? msg : null; this.note = ""; this.render(); }

  onNote(msg) { this.say(msg.text); }

  async onFrame(msg) {
    if (msg.kind === "captured") {
      await this.editor.load(msg.frame_id, msg.rgb, msg.mask);
      $("teach-canvas").focus();
    } else if (msg.kind === "suggestion" && msg.frame_id === this.editor.frameId) {
      await this.editor.replaceMask(msg.mask);
    } else if (msg.kind === "before_after") {
      await Promise.all([drawTinted($("teach-before"), msg.rgb, msg.mask), drawTinted($("teach-after"), msg.rgb, msg.after)]);
      $("teach-compare").hidden = false;
    }
    this.render();
  }

  renderFrames() {
    const s = this.state, list = $("teach-frames");
    const key = s ? JSON.stringify([s.frames, s.corrected, this.editor.frameId]) : "";
    if (list.dataset.key === key) return;   // rebuilt only when the frames change
    list.dataset.key = key;
    list.replaceChildren(...(s ? s.frames : []).map((id, i) => {
      const li = document.createElement("li"), b = document.createElement("button");
      b.type = "button";
      b.className = "action";
      b.textContent = `Frame ${i + 1}${s.corrected.includes(id) ? " (corrected)" : ""}${id === this.editor.frameId ? ", on show" : ""}`;
      b.addEventListener("click", () => {
        if (this.editor.dirty && !confirm("The correction on show is not saved. Open another frame anyway?")) return;
        this.send({type: "teach", op: "open", frame_id: id});
      });
      li.append(b);
      return li;
    }));
  }

  render() {
    const s = this.state, e = this.editor, training = !!s && s.status === "training";
    $("teach-profile").textContent = s ? `(${s.profile})` : "";
    $("teach-message").textContent = this.note || (s ? s.message : "The segmenter has not answered yet: is it running?");
    $("teach-weights").textContent = !s ? "-" : s.weights === "taught" ? `taught for ${s.profile}` : "the shipped ones";
    $("teach-count").textContent = !s ? "-" : `${s.frames.length} captured, ${s.corrected.length} corrected`;
    this.renderFrames();
    const editing = !!e.frameId && !!e.bits;
    $("teach-undo").disabled = !editing || !e.canUndo();
    $("teach-suggest").disabled = !editing;
    $("teach-save").disabled = !editing;
    $("teach-forget").disabled = !editing;
    $("teach-capture").disabled = !s;
    $("teach-train").disabled = !s || training || s.corrected.length < 2;
    $("teach-cancel").disabled = !training;
    $("teach-keep").disabled = !s || s.status !== "trained";
    $("teach-restore").disabled = !s || training || !s.can_restore;
    $("teach-progress").value = s ? s.progress : 0;
    $("teach-progress").hidden = !training && !(s && s.status === "trained");
    $("teach-comb").textContent = s ? s.comb_note : "";
    $("teach-iou").textContent = s && s.iou_before !== null && s.iou_after !== null
      ? `Frame kept out of training: IoU ${s.iou_before.toFixed(2)} with the weights in use, ${s.iou_after.toFixed(2)} with the new ones.` : "";
    $("teach-strokes").textContent = editing ? `${e.strokes} brush stroke${e.strokes === 1 ? "" : "s"}${e.dirty ? ", not saved" : ""}` : "";
    document.querySelectorAll('input[name="teach-tool"]').forEach((r) => { r.checked = r.value === e.tool; });
    if (Number($("teach-size").value) !== e.radius) $("teach-size").value = e.radius;
  }
}

async function drawTinted(canvas, rgbUrl, maskUrl) {
  const [img, mask] = await Promise.all([loadImage(rgbUrl), loadImage(maskUrl)]);
  canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
  const g = canvas.getContext("2d");
  g.drawImage(img, 0, 0);
  const frame = g.getImageData(0, 0, canvas.width, canvas.height);
  const m = document.createElement("canvas");
  m.width = canvas.width; m.height = canvas.height;
  m.getContext("2d").drawImage(mask, 0, 0);
  const bits = m.getContext("2d").getImageData(0, 0, m.width, m.height).data, px = frame.data;
  for (let i = 0; i < px.length; i += 4) {
    if (bits[i] > 127) { px[i] = px[i] * 0.55; px[i + 1] = px[i + 1] * 0.55 + 110; px[i + 2] = px[i + 2] * 0.55 + 115; }
  }
  g.putImageData(frame, 0, 0);
}
