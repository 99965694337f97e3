/* bumpmap's image viewer: one file, plain JS and CSS, no build step, nothing from the
 * network. `bumpmap serve` serves it as /page/viewer.js; the report writers
 * (`compare`, `sweep`, `regress --report`) inline it into their pages
 * (`bumpmap::report::viewer`), so every page shows images the same way.
 *
 * Exact pixels: images arrive as PNG bytes (fetched from the server, or base64 in a
 * page opened from file://, where a canvas that drew an <img> could not be read
 * back) and are decoded here, by `decodePng` (inflate is the browser's
 * DecompressionStream), or as raw RGBA bytes (`imageOfRgba`: `bumpmap serve`'s
 * /render.rgba, put on a canvas as they are), so no colour management, premultiplied alpha or
 * resampling stands between the file and the screen. A pixel is shown with its RGB
 * as stored, opaque (an RGBA image's alpha is its coverage: where it is 0 the RGB
 * is the scene's background). Drawn with no smoothing at or past 1:1, so each image
 * pixel is a square of whole device pixels, and read back by the browser tests.
 *
 * Modes: side by side, swipe (a draggable divider between any two images), blink
 * (keys 1 to 9), single images (a report's tabs), and the difference heatmaps on
 * compare's scale (its colour bar drawn beside them, never inside). Zoom (wheel,
 * about the pointer) and pan (drag) are one state shared by every pane. The
 * inspector shows, for the pixel under the pointer, x and y, (s, t) where known,
 * each image's RGB and each pair's |Δ| (largest channel difference of the two
 * 8-bit images).
 */
(function () {
  "use strict";

  const CSS = `
.bmv { --bmv-bg: #111114; --bmv-panel: #1d1d22; --bmv-line: #3a3a44; --bmv-text: #e6e6e6; --bmv-dim: #a0a0aa;
  --bmv-accent: #8cb4ff; color: var(--bmv-text); background: var(--bmv-panel); border: 1px solid var(--bmv-line);
  border-radius: 6px; padding: 8px; font: 13px/1.4 system-ui, sans-serif; }
.bmv-bar { display: flex; flex-wrap: wrap; gap: 6px 14px; align-items: center; margin-bottom: 8px; }
.bmv-group { display: flex; gap: 4px; align-items: center; }
.bmv button, .bmv select { font: inherit; color: var(--bmv-text); background: #2a2a31; border: 1px solid var(--bmv-line);
  border-radius: 4px; padding: 2px 9px; cursor: pointer; }
.bmv button[aria-pressed="true"] { background: #3d5a8c; border-color: var(--bmv-accent); }
.bmv .bmv-dim { color: var(--bmv-dim); }
.bmv-main { display: flex; gap: 10px; align-items: flex-start; }
.bmv-panes { flex: 1; display: grid; gap: 8px; min-width: 0; }
.bmv-pane { position: relative; min-width: 0; }
.bmv-pane h4 { margin: 0 0 3px; font-size: 13px; font-weight: 600; white-space: nowrap; overflow: hidden;
  text-overflow: ellipsis; }
.bmv-pane h4 .bmv-dim { font-weight: normal; }
.bmv-frame { position: relative; background: var(--bmv-bg); border: 1px solid var(--bmv-line); overflow: hidden;
  touch-action: none; cursor: crosshair; }
.bmv-frame canvas { display: block; width: 100%; height: 100%; }
.bmv-frame.bmv-dragging { cursor: grabbing; }
.bmv-pending { position: absolute; inset: 0; display: flex; align-items: center; justify-content: center;
  color: var(--bmv-dim); font-style: italic; pointer-events: none; }
.bmv-divider { position: absolute; top: 0; bottom: 0; width: 0; border-left: 2px solid #fff;
  box-shadow: 0 0 0 1px #000; pointer-events: none; }
.bmv-handle { position: absolute; top: 50%; width: 22px; height: 44px; margin: -22px 0 0 -12px; background: #fff;
  border: 1px solid #000; border-radius: 5px; cursor: ew-resize; pointer-events: auto; }
.bmv-swipe-label { position: absolute; top: 4px; padding: 1px 6px; background: rgba(0,0,0,.65); border-radius: 3px;
  font-size: 12px; pointer-events: none; }
.bmv-side { width: 250px; flex: none; display: flex; flex-direction: column; gap: 10px; }
.bmv-inspector table { border-collapse: collapse; width: 100%; font: 12px ui-monospace, Menlo, Consolas, monospace; }
.bmv-inspector td, .bmv-inspector th { padding: 1px 4px; text-align: left; border: 0; font-weight: normal; }
.bmv-inspector td:last-child { text-align: right; }
.bmv-swatch { display: inline-block; width: 10px; height: 10px; border: 1px solid #777; vertical-align: middle;
  margin-right: 4px; }
.bmv-scale { display: flex; gap: 6px; }
.bmv-scale canvas { width: 22px; height: 220px; border: 1px solid var(--bmv-text); }
.bmv-ticks { position: relative; height: 222px; width: 40px; font-size: 11px; }
.bmv-ticks span { position: absolute; left: 0; transform: translateY(-50%); white-space: nowrap; }
.bmv-legend { font-size: 12px; }
.bmv-hatch { display: inline-block; width: 14px; height: 14px; border: 1px solid #777;
  background: repeating-linear-gradient(45deg, #ff00c8 0 3px, #000 3px 6px); }
.bmv-metrics { border-collapse: collapse; font-size: 13px; margin-top: 8px; }
.bmv-metrics td, .bmv-metrics th { border: 1px solid var(--bmv-line, #444); padding: 3px 8px; text-align: right; }
.bmv-metrics th:first-child, .bmv-metrics td:first-child { text-align: left; }
`;

  // ---------------------------------------------------------------- bytes

  /** The bytes of a base64 string. */
  function base64Bytes(text) {
    const bin = atob(text);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  /** Inflates a zlib stream (RFC 1950), given as byte arrays, with the browser's own inflate. */
  async function inflate(parts) {
    const stream = new Blob(parts).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  /** Decodes an 8-bit, non-interlaced grey, RGB, grey+alpha or RGBA PNG into an image (see `makeImage`). */
  async function decodePng(bytes) {
    const signature = [137, 80, 78, 71, 13, 10, 26, 10];
    if (bytes.length < 8 || signature.some((b, i) => bytes[i] !== b)) throw new Error("not a PNG");
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    let pos = 8, width = 0, height = 0, depth = 0, type = 0, interlace = 0;
    const idat = [];
    while (pos + 12 <= bytes.length) {
      const length = view.getUint32(pos);
      const name = String.fromCharCode(bytes[pos + 4], bytes[pos + 5], bytes[pos + 6], bytes[pos + 7]);
      if (name === "IHDR") {
        width = view.getUint32(pos + 8);
        height = view.getUint32(pos + 12);
        [depth, type, interlace] = [bytes[pos + 16], bytes[pos + 17], bytes[pos + 20]];
      } else if (name === "IDAT") {
        idat.push(bytes.subarray(pos + 8, pos + 8 + length));
      } else if (name === "IEND") {
        break;
      }
      pos += 12 + length;
    }
    const channels = { 0: 1, 2: 3, 4: 2, 6: 4 }[type];
    if (depth !== 8 || !channels || interlace !== 0 || !width || !height) {
      throw new Error(`unsupported PNG: bit depth ${depth}, colour type ${type}, interlace ${interlace}`);
    }
    const raw = await inflate(idat);
    const stride = width * channels;
    if (raw.length < height * (stride + 1)) throw new Error("truncated PNG data");
    // Unfiltered row by row, one tight loop per filter type (the renders are all Up: this is most of the
    // decoding time of a 512² image).
    const px = new Uint8Array(height * stride);
    const bpp = channels;
    for (let y = 0; y < height; y++) {
      const filter = raw[y * (stride + 1)];
      const src = y * (stride + 1) + 1, dst = y * stride, up = dst - stride;
      const first = y === 0;
      switch (filter) {
        case 0:
          px.set(raw.subarray(src, src + stride), dst);
          break;
        case 1:
          for (let i = 0; i < bpp; i++) px[dst + i] = raw[src + i];
          for (let i = bpp; i < stride; i++) px[dst + i] = (raw[src + i] + px[dst + i - bpp]) & 255;
          break;
        case 2:
          if (first) px.set(raw.subarray(src, src + stride), dst);
          else for (let i = 0; i < stride; i++) px[dst + i] = (raw[src + i] + px[up + i]) & 255;
          break;
        case 3:
          for (let i = 0; i < stride; i++) {
            const a = i >= bpp ? px[dst + i - bpp] : 0, b = first ? 0 : px[up + i];
            px[dst + i] = (raw[src + i] + ((a + b) >> 1)) & 255;
          }
          break;
        case 4:
          for (let i = 0; i < stride; i++) {
            const a = i >= bpp ? px[dst + i - bpp] : 0;
            const b = first ? 0 : px[up + i];
            const c = i >= bpp && !first ? px[up + i - bpp] : 0;
            const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
            px[dst + i] = (raw[src + i] + (pa <= pb && pa <= pc ? a : pb <= pc ? b : c)) & 255;
          }
          break;
        default: throw new Error(`bad PNG filter ${filter} on row ${y}`);
      }
    }
    const n = width * height;
    if (channels === 3) return makeImage(width, height, px, null); // the samples are the RGB
    const rgb = new Uint8Array(n * 3);
    const alpha = type === 4 || type === 6 ? new Uint8Array(n) : null;
    for (let i = 0; i < n; i++) {
      const s = i * channels;
      if (channels >= 3) {
        rgb[3 * i] = px[s]; rgb[3 * i + 1] = px[s + 1]; rgb[3 * i + 2] = px[s + 2];
      } else {
        rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = px[s];
      }
      if (alpha) alpha[i] = px[s + channels - 1];
    }
    return makeImage(width, height, rgb, alpha);
  }

  /** An image: its RGB, its alpha (coverage; null when opaque) and an offscreen canvas of it, opaque. */
  function makeImage(width, height, rgb, alpha) {
    const canvas = document.createElement("canvas");
    canvas.width = width;
    canvas.height = height;
    const ctx = canvas.getContext("2d");
    const data = ctx.createImageData(width, height);
    const d = data.data;
    for (let i = 0, j = 0, n = width * height; i < n; i++, j += 3) {
      const k = 4 * i;
      d[k] = rgb[j];
      d[k + 1] = rgb[j + 1];
      d[k + 2] = rgb[j + 2];
      d[k + 3] = 255;
    }
    ctx.putImageData(data, 0, 0);
    return { width, height, rgb, alpha, canvas };
  }

  /**
   * An opaque image from raw RGBA8 bytes (`bumpmap serve`'s /render.rgba, alpha 255): drawn from the bytes
   * as they are (no copy into the canvas but the browser's own), its RGB taken from them when first asked
   * for (the inspector, a computed heatmap).
   */
  function imageOfRgba(width, height, rgba) {
    const canvas = document.createElement("canvas");
    canvas.width = width;
    canvas.height = height;
    const pixels = new Uint8ClampedArray(rgba.buffer, rgba.byteOffset, width * height * 4);
    canvas.getContext("2d").putImageData(new ImageData(pixels, width, height), 0, 0);
    let rgb = null;
    return {
      width, height, alpha: null, canvas,
      get rgb() {
        if (!rgb) {
          rgb = new Uint8Array(width * height * 3);
          for (let i = 0, j = 0, n = width * height * 4; i < n; i += 4, j += 3) {
            rgb[j] = rgba[i]; rgb[j + 1] = rgba[i + 1]; rgb[j + 2] = rgba[i + 2];
          }
        }
        return rgb;
      },
    };
  }

  /** Whether pixel `i` of `image` shows the surface (alpha > 0, or an opaque image). */
  function covered(image, i) {
    return !image.alpha || image.alpha[i] > 0;
  }

  /** The largest channel |difference| of pixel `i` in two images of one size. */
  function delta(a, b, i) {
    let d = 0;
    for (let c = 0; c < 3; c++) d = Math.max(d, Math.abs(a.rgb[3 * i + c] - b.rgb[3 * i + c]));
    return d;
  }

  /**
   * The heatmap of two 8-bit images on compare's scale: the colour of each covered pixel's largest channel
   * |difference| (`scale.levels[d]`, computed by bumpmap for every whole level), `scale.outside` where
   * neither covers it, `scale.mismatch` where one does. (Against compare's exact reference the server and
   * the reports send bumpmap's own heatmap instead.)
   */
  function heatmapOf(a, b, scale) {
    const n = a.width * a.height;
    const rgb = new Uint8Array(n * 3);
    for (let i = 0; i < n; i++) {
      const ca = covered(a, i), cb = covered(b, i);
      const c = ca && cb ? scale.levels[delta(a, b, i)] : ca || cb ? scale.mismatch : scale.outside;
      rgb.set(c, 3 * i);
    }
    return makeImage(a.width, a.height, rgb, null);
  }

  /**
   * Where two 8-bit images differ, made plain even for a change of one level: unchanged pixels as the first
   * image's grey at 30% (so the picture is recognisable), changed pixels in the bright end of compare's
   * scale, from orange (1 level) to pale yellow (255 levels), where no unchanged pixel can be.
   */
  function amplifiedOf(a, b, scale) {
    const n = a.width * a.height;
    const rgb = new Uint8Array(n * 3);
    for (let i = 0; i < n; i++) {
      const d = delta(a, b, i);
      if (d === 0) {
        const y = Math.round(0.3 * (0.2126 * a.rgb[3 * i] + 0.7152 * a.rgb[3 * i + 1] + 0.0722 * a.rgb[3 * i + 2]));
        rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = y;
      } else {
        rgb.set(scale.colors[Math.round(160 + 95 * Math.min(1, Math.log2(1 + d) / 8))], 3 * i);
      }
    }
    return makeImage(a.width, a.height, rgb, null);
  }

  /** An overlay that hatches the pixels where `mask` is visible (alpha > 0), clear elsewhere. */
  function hatchOf(mask) {
    const canvas = document.createElement("canvas");
    canvas.width = mask.width;
    canvas.height = mask.height;
    const ctx = canvas.getContext("2d");
    const data = ctx.createImageData(mask.width, mask.height);
    for (let y = 0; y < mask.height; y++) {
      for (let x = 0; x < mask.width; x++) {
        const i = y * mask.width + x;
        if (mask.alpha ? mask.alpha[i] > 0 : mask.rgb[3 * i] > 0) {
          const on = (x + y) % 4 < 2;
          data.data.set(on ? [255, 0, 200, 200] : [0, 0, 0, 90], 4 * i);
        }
      }
    }
    ctx.putImageData(data, 0, 0);
    return canvas;
  }

  // ---------------------------------------------------------------- the viewer

  const ZOOMS = [1 / 16, 1 / 8, 1 / 4, 1 / 3, 1 / 2, 2 / 3, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64];

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") e.className = v;
      else if (k === "text") e.textContent = v;
      else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
      else if (v !== null && v !== undefined) e.setAttribute(k, v);
    }
    for (const c of children) e.append(c);
    return e;
  }

  function fmt(v, digits) {
    return v === null || v === undefined ? "—" : Number(v).toFixed(digits);
  }

  function pct(f) {
    const p = 100 * f;
    return (Math.abs(p) < 0.05 ? 0 : p).toFixed(1) + "%";
  }

  /**
   * A viewer in `root`. `config`:
   * - `images`: `[{id, label, side}]` in order (keys 1 to 9 blink them); `side: true` puts it in side by side;
   * - `pairs`: `[{id, label, a, b, computed, amplified}]`: the image ids each pair compares; `computed: true`
   *   makes its heatmap here from the two images (`amplified`: `amplifiedOf`; else `setHeatmap` gives bumpmap's);
   * - `start`: the mode shown first (default: the first);
   * - `overlay`: `{id, label}`: an image whose visible pixels are hatched over every view (a toggle);
   * - `modes`: `[{id, label, kind, images}]`, kind `side`, `swipe`, `blink`, `single` (one image, `images[0]`)
   *   or `heatmap`; default: side by side, swipe, blink, heatmap;
   * - `scale`: compare's heatmap scale (`bumpmap::report::heatmap::Scale`);
   * - `onchange(state)`: called when the view state changes (mode, zoom, pan, swipe, blink).
   */
  class Viewer {
    constructor(root, config) {
      injectStyle();
      this.root = root;
      this.config = config;
      this.images = new Map(); // id → image, or null while pending
      this.heatmaps = new Map(); // pair id → image
      this.st = null;
      this.modes = config.modes || [
        { id: "side", label: "side by side", kind: "side" },
        { id: "swipe", label: "swipe", kind: "swipe" },
        { id: "blink", label: "blink", kind: "blink" },
        { id: "heatmap", label: "heatmap", kind: "heatmap" },
      ];
      const ids = config.images.map((i) => i.id);
      this.state = {
        mode: this.modes.some((m) => m.id === config.start) ? config.start : this.modes[0].id,
        zoom: null, // device pixels per image pixel; null: fit on first draw
        cx: null, cy: null, // the image point at the panes' centre
        a: ids[0], b: ids[Math.min(1, ids.length - 1)], swipe: 0.5,
        blink: 0,
      };
      this.hover = null;
      this.panes = [];
      this.hatch = null; // the overlay, once its image is there
      if (!Viewer.active) Viewer.active = this;
      this.build();
      this.observer = new ResizeObserver(() => this.layout());
      this.observer.observe(this.panesEl);
      document.addEventListener("keydown", (e) => this.onKey(e));
      this.setMode(this.state.mode);
    }

    build() {
      const c = this.config;
      this.root.classList.add("bmv");
      this.root.textContent = "";
      this.modeButtons = this.modes.map((m) =>
        el("button", { type: "button", "data-mode": m.id, text: m.label, onclick: () => this.setMode(m.id) }));
      const options = () => c.images.map((i) => el("option", { value: i.id, text: i.label }));
      this.selA = el("select", { "data-swipe": "a", onchange: () => this.update({ a: this.selA.value }) }, ...options());
      this.selB = el("select", { "data-swipe": "b", onchange: () => this.update({ b: this.selB.value }) }, ...options());
      this.swipeGroup = el("span", { class: "bmv-group" }, "left", this.selA, "right", this.selB);
      this.blinkGroup = el("span", { class: "bmv-group bmv-dim" });
      this.zoomLabel = el("span", { class: "bmv-dim", "data-zoom-label": "" });
      const zoomGroup = el("span", { class: "bmv-group" },
        el("button", { type: "button", "data-zoom": "fit", text: "fit", onclick: () => this.fit() }),
        el("button", { type: "button", "data-zoom": "1", text: "1:1", onclick: () => this.zoomTo(1) }),
        el("button", { type: "button", "data-zoom": "in", text: "+", onclick: () => this.step(1) }),
        el("button", { type: "button", "data-zoom": "out", text: "−", onclick: () => this.step(-1) }),
        this.zoomLabel);
      const bar = el("div", { class: "bmv-bar" },
        el("span", { class: "bmv-group" }, ...this.modeButtons), this.swipeGroup, this.blinkGroup, zoomGroup);
      if (c.overlay) {
        this.overlayBox = el("input", { type: "checkbox", "data-overlay": "", onchange: () => this.invalidate() });
        this.overlayBox.checked = true;
        bar.append(el("label", { class: "bmv-group" }, this.overlayBox, el("span", { class: "bmv-hatch" }), c.overlay.label));
      }
      this.root.addEventListener("pointerenter", () => { Viewer.active = this; });
      this.panesEl = el("div", { class: "bmv-panes" });
      this.inspector = el("div", { class: "bmv-inspector", "data-inspector": "" });
      this.scaleEl = this.buildScale();
      const side = el("div", { class: "bmv-side" }, this.inspector, this.scaleEl);
      this.root.append(bar, el("div", { class: "bmv-main" }, this.panesEl, side));
      this.renderInspector();
    }

    /** The colour bar and legend, drawn apart from the images. */
    buildScale() {
      const s = this.config.scale;
      const wrap = el("div", { class: "bmv-scale-wrap", "data-scale": "" });
      if (!s) return wrap;
      const bar = el("canvas", { width: 1, height: 256 });
      const ctx = bar.getContext("2d");
      for (let i = 0; i < 256; i++) {
        const [r, g, b] = s.colors[255 - i];
        ctx.fillStyle = `rgb(${r},${g},${b})`;
        ctx.fillRect(0, i, 1, 1);
      }
      const ticks = el("div", { class: "bmv-ticks" });
      for (const t of s.ticks) {
        const pos = Math.min(1, Math.log2(1 + t) / 8);
        ticks.append(el("span", { style: `top:${(1 - pos) * 220 + 1}px`, text: "– " + t }));
      }
      const swatch = (c) => el("span", { class: "bmv-swatch", style: `background:rgb(${c.join(",")})` });
      wrap.append(
        el("div", { text: "|difference|, 8-bit levels (log)" }),
        el("div", { class: "bmv-scale" }, bar, ticks),
        el("div", { class: "bmv-legend" }, swatch(s.outside), "no surface"),
        el("div", { class: "bmv-legend" }, swatch(s.mismatch), "in one image only"));
      return wrap;
    }

    // ----- data

    /** Sets image `id` (an image from `decodePng`), or marks it pending with `null`. */
    setImage(id, image) {
      this.images.set(id, image);
      if (this.config.overlay && id === this.config.overlay.id) this.hatch = image ? hatchOf(image) : null;
      for (const p of this.config.pairs || []) {
        if (p.computed && (p.a === id || p.b === id)) this.heatmaps.delete(p.id);
      }
      this.invalidate();
    }

    /** Sets a pair's heatmap (bumpmap's, on compare's scale), or `null` while pending. */
    setHeatmap(pairId, image) {
      this.heatmaps.set(pairId, image);
      this.invalidate();
    }

    /** The exact (s, t) at every pixel centre: `width × height` pairs of floats, NaN off the surface. */
    setSt(st) {
      this.st = st;
      this.renderInspector();
    }

    heatmap(pair) {
      if (!this.heatmaps.get(pair.id) && pair.computed) {
        const a = this.images.get(pair.a), b = this.images.get(pair.b);
        if (a && b && a.width === b.width && a.height === b.height) {
          const of = pair.amplified ? amplifiedOf : heatmapOf;
          this.heatmaps.set(pair.id, of(a, b, this.config.scale));
        }
      }
      return this.heatmaps.get(pair.id) || null;
    }

    /** The size every image has (the first one known). */
    size() {
      for (const img of [...this.images.values(), ...this.heatmaps.values()]) if (img) return [img.width, img.height];
      return null;
    }

    // ----- state

    /** Changes the view state and redraws. */
    update(changes, quiet) {
      Object.assign(this.state, changes);
      if ("mode" in changes || "a" in changes || "b" in changes || "blink" in changes) this.layoutPanes();
      this.invalidate();
      if (!quiet && this.config.onchange) this.config.onchange(this.getState());
    }

    /** The view state, for a URL. */
    getState() {
      return Object.assign({}, this.state);
    }

    /** Restores a state from `getState`. */
    setState(state) {
      const ok = (id) => this.config.images.some((i) => i.id === id);
      const s = {};
      if (this.modes.some((m) => m.id === state.mode)) s.mode = state.mode;
      for (const k of ["zoom", "cx", "cy", "swipe", "blink"]) {
        if (Number.isFinite(state[k])) s[k] = state[k];
      }
      if (ok(state.a)) s.a = state.a;
      if (ok(state.b)) s.b = state.b;
      this.update(s, true);
    }

    setMode(id) {
      this.update({ mode: id });
    }

    mode() {
      return this.modes.find((m) => m.id === this.state.mode) || this.modes[0];
    }

    onKey(e) {
      if (Viewer.active !== this) return;
      const t = e.target;
      if (t && (t.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(t.tagName))) return;
      if (e.ctrlKey || e.metaKey || e.altKey) return;
      const n = Number(e.key);
      const blink = this.modes.find((m) => m.kind === "blink");
      if (blink && Number.isInteger(n) && n >= 1 && n <= this.config.images.length) {
        this.update({ mode: blink.id, blink: n - 1 });
        e.preventDefault();
      }
    }

    // ----- layout

    /** The panes of the current mode: what each draws. */
    layoutPanes() {
      const m = this.mode();
      const images = this.config.images;
      let panes;
      if (m.kind === "side") {
        const ids = m.images || images.filter((i) => i.side).map((i) => i.id);
        panes = ids.map((id) => ({ kind: "image", id }));
      } else if (m.kind === "single") {
        panes = [{ kind: "image", id: m.images[0] }];
      } else if (m.kind === "blink") {
        const i = Math.min(this.state.blink, images.length - 1);
        panes = [{ kind: "image", id: images[i].id }];
      } else if (m.kind === "swipe") {
        panes = [{ kind: "swipe" }];
      } else {
        panes = (this.config.pairs || []).map((p) => ({ kind: "heatmap", pair: p }));
        if (this.state.zoom !== null && this.state.zoom < 1) this.state.zoom = 1; // heatmaps never shrink at first
      }
      this.panesEl.textContent = "";
      this.panesEl.style.gridTemplateColumns = `repeat(${Math.max(1, panes.length)}, minmax(0, 1fr))`;
      this.panes = panes.map((p) => this.makePane(p));
      for (const b of this.modeButtons) b.setAttribute("aria-pressed", String(b.dataset.mode === m.id));
      this.swipeGroup.style.display = m.kind === "swipe" ? "" : "none";
      this.selA.value = this.state.a;
      this.selB.value = this.state.b;
      this.blinkGroup.style.display = m.kind === "blink" ? "" : "none";
      this.blinkGroup.textContent = images.map((im, i) => `${i + 1} ${im.label}`).slice(0, 9).join(" · ");
      // The bar is compare's scale: not for an amplified view, which says its colours in its title.
      const onScale = (this.config.pairs || []).some((p) => !p.amplified);
      this.scaleEl.style.display = m.kind === "heatmap" && onScale ? "" : "none";
      this.root.dataset.mode = m.id;
      this.layout();
    }

    makePane(spec) {
      const canvas = el("canvas");
      const frame = el("div", { class: "bmv-frame" }, canvas);
      const title = el("h4");
      const pane = Object.assign({ canvas, frame, title, pending: null }, spec);
      const wrap = el("div", { class: "bmv-pane" }, title, frame);
      if (spec.kind === "image") wrap.dataset.image = spec.id;
      if (spec.kind === "heatmap") wrap.dataset.heatmap = spec.pair.id;
      if (spec.kind === "swipe") {
        pane.divider = el("div", { class: "bmv-divider", "data-divider": "" });
        pane.handle = el("div", { class: "bmv-handle", "data-handle": "" });
        pane.divider.append(pane.handle);
        pane.labelA = el("span", { class: "bmv-swipe-label", style: "left:4px" });
        pane.labelB = el("span", { class: "bmv-swipe-label", style: "right:4px" });
        frame.append(pane.divider, pane.labelA, pane.labelB);
        this.dragDivider(pane);
        wrap.dataset.swipe = "";
      }
      pane.pending = el("div", { class: "bmv-pending" });
      frame.append(pane.pending);
      this.panesEl.append(wrap);
      this.interact(pane);
      return pane;
    }

    /** Sizes the canvases to their boxes, in device pixels. */
    layout() {
      const size = this.size() || [256, 256];
      const dpr = window.devicePixelRatio || 1;
      const width = this.panesEl.clientWidth;
      const n = Math.max(1, this.panes.length);
      const paneW = Math.floor((width - 8 * (n - 1)) / n) - 2;
      // As tall as the image at the pane's width, at most 560 pixels or 75% of the window's height.
      const paneH = Math.max(120, Math.min(Math.round((paneW * size[1]) / size[0]), 560, Math.round(0.75 * innerHeight)));
      for (const p of this.panes) {
        p.frame.style.height = paneH + "px";
        p.canvas.width = Math.max(1, Math.round(p.frame.clientWidth * dpr));
        p.canvas.height = Math.max(1, Math.round(paneH * dpr));
      }
      this.invalidate();
    }

    /** The zoom that shows the whole image in a pane: a whole factor when it fits, else below 1. */
    fitZoom() {
      const size = this.size();
      const p = this.panes[0];
      if (!size || !p) return 1;
      const f = Math.min(p.canvas.width / size[0], p.canvas.height / size[1]);
      return f >= 1 ? Math.floor(f) : f;
    }

    fit() {
      const size = this.size();
      if (size) this.update({ zoom: this.fitZoom(), cx: size[0] / 2, cy: size[1] / 2 });
    }

    zoomTo(z, at) {
      const size = this.size();
      if (!size) return;
      const s = this.state;
      let [cx, cy] = [s.cx ?? size[0] / 2, s.cy ?? size[1] / 2];
      if (at) {
        // Keep the image point under the pointer where it is.
        const old = s.zoom;
        cx = at.ix + ((cx - at.ix) * old) / z;
        cy = at.iy + ((cy - at.iy) * old) / z;
      }
      this.update({ zoom: z, cx, cy });
    }

    step(dir, at) {
      const z = this.state.zoom || 1;
      const next = dir > 0 ? ZOOMS.find((v) => v > z + 1e-9) : [...ZOOMS].reverse().find((v) => v < z - 1e-9);
      if (next) this.zoomTo(next, at);
    }

    /** Where image pixel (0, 0)'s corner falls on a pane's canvas, and the zoom. */
    transform(pane) {
      const s = this.state;
      const z = s.zoom;
      let ox = pane.canvas.width / 2 - s.cx * z;
      let oy = pane.canvas.height / 2 - s.cy * z;
      if (z >= 1) [ox, oy] = [Math.round(ox), Math.round(oy)]; // whole device pixels: exact at 1:1
      return { z, ox, oy };
    }

    /** The image pixel under a pointer event in a pane, or null off the image. */
    pixelAt(pane, e) {
      const r = pane.canvas.getBoundingClientRect();
      const dpr = pane.canvas.width / r.width;
      const { z, ox, oy } = this.transform(pane);
      const fx = ((e.clientX - r.left) * dpr - ox) / z, fy = ((e.clientY - r.top) * dpr - oy) / z;
      return { ix: fx, iy: fy, x: Math.floor(fx), y: Math.floor(fy), px: (e.clientX - r.left) * dpr };
    }

    interact(pane) {
      const f = pane.frame;
      let drag = null;
      f.addEventListener("pointerdown", (e) => {
        if (e.target === pane.handle || e.button !== 0) return;
        drag = { x: e.clientX, y: e.clientY, cx: this.state.cx, cy: this.state.cy };
        f.setPointerCapture(e.pointerId);
        f.classList.add("bmv-dragging");
      });
      f.addEventListener("pointermove", (e) => {
        if (drag) {
          const dpr = pane.canvas.width / pane.canvas.getBoundingClientRect().width;
          const z = this.state.zoom;
          this.update({ cx: drag.cx - ((e.clientX - drag.x) * dpr) / z, cy: drag.cy - ((e.clientY - drag.y) * dpr) / z });
        }
        this.inspect(this.pixelAt(pane, e));
      });
      const end = () => {
        drag = null;
        f.classList.remove("bmv-dragging");
      };
      // The marker goes with the pointer; the inspector keeps the last pixel's values.
      f.addEventListener("pointerleave", () => {
        if (this.hover && this.state.zoom >= 6) this.invalidate();
        this.marked = null;
      });
      f.addEventListener("pointerenter", () => { this.marked = true; });
      f.addEventListener("pointerup", end);
      f.addEventListener("pointercancel", end);
      f.addEventListener("wheel", (e) => {
        e.preventDefault();
        this.step(e.deltaY < 0 ? 1 : -1, this.pixelAt(pane, e));
      }, { passive: false });
    }

    dragDivider(pane) {
      let dragging = false;
      pane.handle.addEventListener("pointerdown", (e) => {
        dragging = true;
        pane.handle.setPointerCapture(e.pointerId);
        e.stopPropagation();
      });
      pane.handle.addEventListener("pointermove", (e) => {
        if (!dragging) return;
        const r = pane.frame.getBoundingClientRect();
        this.update({ swipe: Math.min(1, Math.max(0, (e.clientX - r.left) / r.width)) });
      });
      const end = () => { dragging = false; };
      pane.handle.addEventListener("pointerup", end);
      pane.handle.addEventListener("pointercancel", end);
    }

    // ----- drawing

    invalidate() {
      if (this.frameRequested) return;
      this.frameRequested = true;
      requestAnimationFrame(() => {
        this.frameRequested = false;
        this.draw();
      });
    }

    draw() {
      const size = this.size();
      if (size && this.state.zoom === null) {
        const z = this.fitZoom();
        Object.assign(this.state, { zoom: this.mode().kind === "heatmap" ? Math.max(1, z) : z });
      }
      if (size && this.state.cx === null) Object.assign(this.state, { cx: size[0] / 2, cy: size[1] / 2 });
      const label = (id) => (this.config.images.find((i) => i.id === id) || { label: id }).label;
      let pending = 0;
      for (const p of this.panes) {
        const ctx = p.canvas.getContext("2d");
        ctx.setTransform(1, 0, 0, 1, 0, 0);
        ctx.fillStyle = "#111114";
        ctx.fillRect(0, 0, p.canvas.width, p.canvas.height);
        let missing = [];
        if (p.kind === "image") {
          p.title.textContent = label(p.id);
          const img = this.images.get(p.id);
          if (img) this.blit(ctx, p, img);
          else missing.push(label(p.id));
        } else if (p.kind === "heatmap") {
          const img = this.heatmap(p.pair);
          p.title.textContent = p.pair.label;
          if (p.pair.note) p.title.append(" ", el("span", { class: "bmv-dim", text: p.pair.note }));
          if (img) this.blit(ctx, p, img);
          else missing.push(p.pair.label);
        } else if (p.kind === "swipe") {
          const a = this.images.get(this.state.a), b = this.images.get(this.state.b);
          const split = Math.round(this.state.swipe * p.canvas.width);
          p.title.textContent = `${label(this.state.a)} | ${label(this.state.b)}`;
          if (a) this.blit(ctx, p, a, 0, split);
          else missing.push(label(this.state.a));
          if (b) this.blit(ctx, p, b, split, p.canvas.width);
          else missing.push(label(this.state.b));
          p.divider.style.left = this.state.swipe * 100 + "%";
          p.frame.dataset.split = split;
          p.labelA.textContent = label(this.state.a);
          p.labelB.textContent = label(this.state.b);
        }
        const t = this.transform(p);
        Object.assign(p.frame.dataset, { ox: t.ox, oy: t.oy, zoom: t.z });
        p.pending.textContent = missing.length ? missing.join(", ") + ": pending…" : "";
        p.frame.dataset.pending = missing.length ? "true" : "false";
        pending += missing.length;
        this.marker(ctx, p);
      }
      const z = this.state.zoom;
      this.zoomLabel.textContent = z ? (z >= 1 ? `${z}:1` : `1:${+(1 / z).toFixed(2)}`) : "";
      this.root.dataset.zoom = z;
      this.root.dataset.pending = pending;
      this.root.dataset.drawn = (Number(this.root.dataset.drawn) || 0) + 1;
      if (this.config.ondraw) this.config.ondraw(pending);
    }

    /** Draws `img` on a pane, between canvas columns `x0` and `x1`. */
    blit(ctx, pane, img, x0 = 0, x1 = pane.canvas.width) {
      const { z, ox, oy } = this.transform(pane);
      ctx.save();
      ctx.beginPath();
      ctx.rect(x0, 0, x1 - x0, pane.canvas.height);
      ctx.clip();
      ctx.imageSmoothingEnabled = z < 1; // pixelated at and past 1:1
      ctx.setTransform(z, 0, 0, z, ox, oy);
      ctx.drawImage(img.canvas, 0, 0);
      if (this.hatch && this.overlayBox.checked && img.width === this.hatch.width) ctx.drawImage(this.hatch, 0, 0);
      ctx.restore();
    }

    /** At 6:1 and closer, outlines the inspected pixel in every pane. */
    marker(ctx, pane) {
      const h = this.hover;
      if (!h || !this.marked || this.state.zoom < 6) return;
      const { z, ox, oy } = this.transform(pane);
      ctx.strokeStyle = "#ff0";
      ctx.lineWidth = 1;
      ctx.strokeRect(ox + h.x * z - 0.5, oy + h.y * z - 0.5, z + 1, z + 1);
    }

    // ----- inspector

    inspect(at) {
      const size = this.size();
      const inside = size && at.x >= 0 && at.y >= 0 && at.x < size[0] && at.y < size[1];
      const hover = inside ? { x: at.x, y: at.y } : null;
      const changed = JSON.stringify(hover) !== JSON.stringify(this.hover);
      this.hover = hover;
      if (changed) {
        this.renderInspector();
        if (this.state.zoom >= 6) this.invalidate();
      }
    }

    renderInspector() {
      const h = this.hover;
      const size = this.size();
      const box = this.inspector;
      box.textContent = "";
      box.append(el("div", { text: "pixel under the pointer", class: "bmv-dim" }));
      const table = el("table");
      box.append(table);
      const row = (label, value, attrs) => table.append(el("tr", attrs || {}, el("th", { text: label }), el("td", { text: value })));
      if (!h || !size) {
        box.dataset.x = box.dataset.y = "";
        row("x, y", "—");
        return;
      }
      const i = h.y * size[0] + h.x;
      box.dataset.x = h.x;
      box.dataset.y = h.y;
      row("x, y", `${h.x}, ${h.y}`, { "data-field": "xy" });
      if (this.st) {
        const s = this.st.data[2 * i], t = this.st.data[2 * i + 1];
        row("(s, t)", Number.isNaN(s) ? "off the surface" : `(${s.toFixed(4)}, ${t.toFixed(4)})`, { "data-field": "st" });
      }
      for (const im of this.config.images) {
        const img = this.images.get(im.id);
        if (this.config.overlay && im.id === this.config.overlay.id) continue;
        let value = "pending";
        const attrs = { "data-image": im.id };
        if (img && img.width === size[0] && img.height === size[1]) {
          const rgb = [img.rgb[3 * i], img.rgb[3 * i + 1], img.rgb[3 * i + 2]];
          attrs["data-rgb"] = rgb.join(",");
          value = rgb.map((v) => String(v).padStart(3)).join(" ") + (covered(img, i) ? "" : " ∅");
        }
        row(im.short || im.label, value, attrs);
      }
      for (const p of this.config.pairs || []) {
        const a = this.images.get(p.a), b = this.images.get(p.b);
        let value = "pending";
        const attrs = { "data-pair": p.id };
        if (a && b && a.width === size[0] && b.width === size[0]) {
          if (covered(a, i) && covered(b, i)) {
            const d = delta(a, b, i);
            attrs["data-delta"] = d;
            value = String(d);
          } else {
            value = covered(a, i) || covered(b, i) ? "in one only" : "no surface";
          }
        }
        row(`|Δ| ${p.short || p.label}`, value, attrs);
      }
    }
  }

  /** The metrics table of compare's `metrics.json` (`id="metrics"`, one `data-pair` row per pair `{id, title}`). */
  function metricsTable(metrics, pairs) {
    const head = ["pair", "compared px", "max_abs", "mean_abs", "rmse", "psnr", "> 1", "> 2", "> 4", "> 8", "coverage mismatch"];
    const table = el("table", { id: "metrics", class: "bmv-metrics" },
      el("tr", {}, ...head.map((h) => el("th", { text: h }))));
    for (const p of pairs) {
      const m = metrics[p.id];
      if (!m) continue;
      const cells = [p.title, String(m.compared), fmt(m.max_abs, 2), fmt(m.mean_abs, 3), fmt(m.rmse, 3),
        m.psnr === null ? "∞" : fmt(m.psnr, 1) + " dB",
        ...m.over.map((o) => `${o.count} (${pct(o.fraction)})`),
        `${m.coverage_mismatch.total} (${m.coverage_mismatch.first_only} + ${m.coverage_mismatch.second_only})`];
      table.append(el("tr", { "data-pair": p.id }, ...cells.map((c) => el("td", { text: c }))));
    }
    return table;
  }

  let styled = false;
  function injectStyle() {
    if (styled) return;
    styled = true;
    document.head.append(el("style", { id: "bmv-style", text: CSS }));
  }

  // ---------------------------------------------------------------- pages written to disk

  /**
   * Starts a viewer in `root` from the data a report embeds (`bumpmap::report::viewer::Data`): images and
   * heatmaps as base64 PNGs, (s, t) as base64 zlib-compressed byte planes of little-endian f32s (`stOfPlanes`). Sets
   * `root.dataset.viewer` to `ready N` once its N images are decoded, or `error: …`.
   */
  async function fromData(root, data, extra) {
    const viewer = new Viewer(root, Object.assign({}, data.config, extra || {}));
    try {
      await load(viewer, data);
      root.dataset.viewer = `ready ${data.images.length + (data.heatmaps || []).length}`;
    } catch (e) {
      root.dataset.viewer = "error: " + e.message;
      throw e;
    }
    return viewer;
  }

  /** Gives `viewer` the images, heatmaps and (s, t) of `data` (as `fromData` takes them). */
  async function load(viewer, data) {
    const images = await Promise.all(data.images.map((i) => decodePng(base64Bytes(i.png))));
    const heatmaps = await Promise.all((data.heatmaps || []).map((h) => decodePng(base64Bytes(h.png))));
    data.images.forEach((i, k) => viewer.setImage(i.id, images[k]));
    (data.heatmaps || []).forEach((h, k) => viewer.setHeatmap(h.id, heatmaps[k]));
    if (data.st) {
      const planes = await inflate([base64Bytes(data.st.zlib_planes)]);
      viewer.setSt({ width: data.st.width, height: data.st.height, data: stOfPlanes(planes) });
    }
  }

  /**
   * (s, t) pairs, s then t for each pixel, from the eight byte planes a report embeds
   * (`bumpmap::report::viewer::st_planes`): plane 4c + b holds byte b (little-endian) of
   * channel c (0: s, 1: t) of every pixel in turn.
   */
  function stOfPlanes(planes) {
    const n = planes.length / 8;
    const bytes = new Uint8Array(planes.length);
    for (let p = 0; p < 8; p++) {
      const plane = planes.subarray(p * n, (p + 1) * n);
      for (let i = 0, k = p; i < n; i++, k += 8) bytes[k] = plane[i];
    }
    return new Float32Array(bytes.buffer);
  }

  /** The data of a script file beside a page (`points/0003.js` calls `deliver`), loaded on request. */
  const waiting = new Map();
  function deliver(name, data) {
    const w = waiting.get(name);
    if (w) {
      waiting.delete(name);
      w.resolve(data);
    }
  }
  function fetchScript(src, name) {
    return new Promise((resolve, reject) => {
      waiting.set(name, { resolve });
      const s = el("script", { src });
      s.onerror = () => {
        waiting.delete(name);
        reject(new Error(`cannot load ${src}`));
      };
      document.head.append(s);
      s.onload = () => s.remove();
    });
  }

  window.BumpmapViewer = { Viewer, el, decodePng, imageOfRgba, base64Bytes, inflate, heatmapOf, metricsTable, fromData, load, deliver, fetchScript };
})();
