// Runs the interactive view's script (bench/report/figures/arm3d.py, VIEW_JS) in node
// against a stand-in DOM and canvas: node arm3d_harness.js FRAGMENT.html
// Prints JSON: the label after load, after a drag + wheel, after moving the slider to the
// last frame, how often each canvas method was called, and the discs (arc x, y, radius)
// of the first draw and of the draw after the drag.
const fs = require("fs");
const frag = fs.readFileSync(process.argv[2], "utf8");
const data = frag.match(/<script type="application\/json" class="arm3d-data">([\s\S]*?)<\/script>/)[1];
const js = frag.match(/<script>([\s\S]*?)<\/script><\/div>$/)[1];
const calls = {};
let arcs = [];
const ctx = new Proxy({}, {
  get(t, k) {
    if (k in t) return t[k];
    calls[k] = calls[k] || 0;
    if (k === "createRadialGradient") return () => { calls[k]++; return { addColorStop() {} }; };
    if (k === "arc") return (x, y, r) => { calls[k]++; arcs.push([x, y, r]); };
    return () => { calls[k]++; };
  },
  set(t, k, v) { t[k] = v; return true; },
});
const on = {};
const el = (name, extra) => Object.assign({ addEventListener: (e, f) => { on[name + ":" + e] = f; } }, extra);
const canvas = el("cv", { width: 760, height: 480, getContext: () => ctx, setPointerCapture() {} });
const slider = el("sl", { value: "0" });
const button = el("bt", { textContent: "play" });
const label = { textContent: "" };
const parts = { "script.arm3d-data": { textContent: data }, canvas: canvas,
  "input.arm3d-t": slider, "button.arm3d-play": button, ".arm3d-label": label };
const root = { querySelector: (sel) => parts[sel] };
global.window = global;
global.document = { currentScript: { parentNode: root } };
eval(js);
const out = { load: label.textContent, arcsLoad: arcs.slice() };
arcs = [];
on["cv:pointerdown"]({ clientX: 0, clientY: 0, pointerId: 1 });
on["cv:pointermove"]({ clientX: 60, clientY: 25 });
out.arcsDrag = arcs.slice();
on["cv:pointerup"]({});
on["cv:wheel"]({ deltaY: -1, preventDefault() {} });
out.rotated = label.textContent;
slider.value = String(JSON.parse(data).frames.length - 1);
on["sl:input"]();
out.last = label.textContent;
out.calls = calls;
console.log(JSON.stringify(out));
