/* The page of `bumpmap serve` (docs/serve.md is the contract with the server).
 *
 * The scene is the server's scene plus a list of `set=KEY=VALUE` overrides, the
 * same as `--set`: every request names it that way, the URL keeps it, and the
 * `bumpmap compare` command line repeats it. The page holds the resolved value of
 * every key (`values`, read from the server's resolved TOML); `sets` are the keys
 * whose value differs from the server's scene, in the schema's order (a variant
 * key first in its table, which drops the other variant's keys as `--set` does).
 *
 * Controls are made from `/api/schema`; the TOML editor beside them is edited in
 * place when a control moves, and posted to `/api/scene` when typed in; the
 * server's answer (its resolved TOML, or a 422 with the parser's message and key)
 * updates the controls. The two conventions come in one answer as raw RGBA bytes
 * (/render.rgba: `bumpmap render`'s pixels, unencoded), the reference and heatmaps as
 * PNG bytes decoded by viewer.js, so what is drawn is what the files hold. Every
 * change is a new `seq` of this page's `client`: the server drops what a later
 * change superseded, and the page shows a pair only when no later pair is on screen.
 * The reference, metrics, heatmaps and (s, t) are asked for once the scene has been
 * still for REFERENCE_DELAY_MS (they take the CPU that lavapipe renders with) and
 * marked pending until they arrive.
 */
(function () {
  "use strict";
  const V = window.BumpmapViewer;
  const REFERENCE_DELAY_MS = 250;
  const EDITOR_DELAY_MS = 300;
  const TYPING_DELAY_MS = 300;
  const $ = (s) => document.querySelector(s);
  const client = "page-" + Math.random().toString(36).slice(2, 12);
  // The token is the URL's query (the server reads it); the page's state is its fragment (the server never sees it).
  const params = new URLSearchParams(location.hash.slice(1));

  const el = V.el;

  // ------------------------------------------------------------ TOML, the little the page needs

  /** A TOML value as the server writes it (`to_toml`): numbers, booleans, basic or literal strings, flat arrays. */
  function parseValue(s) {
    s = s.trim();
    if (s.startsWith("'") && s.endsWith("'")) return s.slice(1, -1);
    try {
      return JSON.parse(s);
    } catch (e) {
      return s;
    }
  }

  /** The values of a resolved scene (the server's `toml`): dotted key → value. */
  function parseResolved(text) {
    const out = {};
    let table = "";
    for (const line of text.split("\n")) {
      const l = line.trim();
      if (!l || l.startsWith("#")) continue;
      let m = /^\[([A-Za-z0-9_.-]+)\]$/.exec(l);
      if (m) {
        table = m[1];
        continue;
      }
      m = /^([A-Za-z0-9_-]+)\s*=\s*(.*)$/.exec(l);
      if (m) out[table ? `${table}.${m[1]}` : m[1]] = parseValue(m[2]);
    }
    return out;
  }

  /** A float as TOML writes one: always with a point or an exponent. */
  function float(v) {
    const s = String(v);
    return /[.eEn]/.test(s) ? s : s + ".0";
  }

  /** `value` as a TOML literal, for key `spec`. Raw text typed into a box is passed on as typed. */
  function literal(spec, value) {
    if (value && value.raw !== undefined) return value.raw;
    if (Array.isArray(value)) {
      return "[" + value.map((v) => (spec.type === "integers" ? String(v) : typeof v === "number" ? float(v) : literalOf(v))).join(", ") + "]";
    }
    if (spec.type === "number" && typeof value === "number") return float(value);
    return literalOf(value);
  }

  function literalOf(v) {
    if (typeof v === "string") return JSON.stringify(v);
    if (Array.isArray(v)) return "[" + v.map(literalOf).join(", ") + "]";
    return String(v);
  }

  /** Whether two values are the same. */
  function same(a, b) {
    return JSON.stringify(a) === JSON.stringify(b);
  }

  /**
   * `text` with `key = lit` in table `table` (`""`: the top level): the key's line replaced (its comment
   * kept), or a line added at the end of the table, or the table added. `null` where the text writes the
   * table in a form this does not edit (dotted keys, an inline table, an array over several lines).
   */
  function setInToml(text, table, name, lit) {
    const lines = text.split("\n");
    let cur = "", header = -1, last = -1, firstHeader = -1;
    for (let i = 0; i < lines.length; i++) {
      const t = lines[i].trim();
      const h = /^\[([^\]]+)\]\s*(#.*)?$/.exec(t);
      if (h) {
        cur = h[1].trim();
        if (firstHeader < 0) firstHeader = i;
        if (cur === table) header = i;
        continue;
      }
      const prefix = table ? table + "." : null;
      if (prefix && cur === "" && (t.startsWith(prefix) || new RegExp(`^${table}\\s*=`).test(t))) return null;
      if (cur !== table) continue;
      const m = /^(\s*)([A-Za-z0-9_-]+)(\s*=\s*)(.*)$/.exec(lines[i]);
      if (m && m[2] === name) {
        let rest = m[4];
        if (rest.trim().startsWith("[") && !rest.includes("]")) return null;
        let comment = "";
        const c = /^([^"'#]*?)(\s+#.*)$/.exec(rest);
        if (c) comment = c[2];
        lines[i] = m[1] + name + m[3] + lit + comment;
        return lines.join("\n");
      }
      if (t && !t.startsWith("#")) last = i;
    }
    const line = `${name} = ${lit}`;
    if (table === "") {
      // After the last top-level line, before the first table.
      const at = last >= 0 ? last + 1 : firstHeader >= 0 ? firstHeader : lines.length;
      lines.splice(at, 0, line);
      return lines.join("\n");
    }
    if (header >= 0) {
      lines.splice((last >= 0 ? last : header) + 1, 0, line);
      return lines.join("\n");
    }
    const end = text.endsWith("\n") || text === "" ? "" : "\n";
    return `${text}${end}\n[${table}]\n${line}\n`;
  }

  /** `text` without the lines of `names` in table `table` (keys a new variant does not take). */
  function removeFromToml(text, table, names) {
    let cur = "";
    return text
      .split("\n")
      .filter((line) => {
        const t = line.trim();
        const h = /^\[([^\]]+)\]\s*(#.*)?$/.exec(t);
        if (h) {
          cur = h[1].trim();
          return true;
        }
        const m = /^([A-Za-z0-9_-]+)\s*=/.exec(t);
        return !(cur === table && m && names.includes(m[1]));
      })
      .join("\n");
  }

  // ------------------------------------------------------------ state

  let schema = null; // /api/schema
  let server = null; // /api/scene of the server's own scene
  let base = {}; // its values
  let values = {}; // the page's scene: dotted key → value (a `{raw}` where typed and not yet accepted)
  let good = null; // the last scene the server accepted: {sets, scene}
  let seq = 0;
  let shownPair = 0; // the seq of the pair of conventions on screen
  let editorStale = false; // the editor's text could not be edited in place; take the server's next TOML
  let playing = false;
  const controls = []; // {spec, table, row, show(values), set(value), msg}
  // Read by scripts/serve-latency: each pair's time from its change to the frame that drew it, and when.
  // `parts`: for each pair drawn, when (after its change) its request left, its first byte and all its pixels had
  // arrived, they were on their canvases, and drawn.
  // `requests`: each pair's answer: its Server-Timing entries, and the fetch's (first_byte, body, fetch).
  const measure = { latencies: [], frames: [], parts: [], requests: [] };
  const changedAt = new Map(); // seq → performance.now() of its change
  let justShown = null; // the seq of the pair set on the viewer, until a frame draws it
  let justShownParts = null;
  let viewer = null;

  const tables = () => schema.tables;
  const tableOf = (key) => tables().find((t) => (t.name ? key.startsWith(t.name + ".") : !key.includes(".")));
  const variantKey = (t) => (t.variant ? (t.name ? `${t.name}.${t.variant}` : t.variant) : null);

  /** The schema entry of `key` under the variant `vals` choose. */
  function specOf(key, vals) {
    const t = tableOf(key);
    if (!t) return null;
    const vk = variantKey(t);
    return t.keys.find((k) => k.key === key && (k.only === null || (vk && k.only.includes(vals[vk])))) || null;
  }

  /** The overrides of the server's scene that make `vals`, in the schema's order. */
  function setsOf(vals) {
    const out = [];
    const seen = new Set();
    for (const t of tables()) {
      for (const k of t.keys) {
        if (seen.has(k.key) || !(k.key in vals)) continue;
        const spec = specOf(k.key, vals);
        if (!spec) continue;
        seen.add(k.key);
        const v = vals[k.key];
        // What the key is without a set: the server's value (a key both variants take keeps it when the
        // variant changes), or, for a key of a variant the server's scene does not choose, its default.
        const without = k.key in base ? base[k.key] : spec.default;
        if (v && v.raw !== undefined) out.push(`${k.key}=${v.raw}`);
        else if (!same(without, v)) out.push(`${k.key}=${literal(spec, v)}`);
      }
    }
    return out;
  }

  function query(sets, extra) {
    const q = new URLSearchParams();
    for (const s of sets) q.append("set", s);
    for (const [k, v] of Object.entries(extra || {})) q.append(k, v);
    return q.toString();
  }

  // ------------------------------------------------------------ controls from the schema

  function axisNames(spec, n) {
    if (/colou?r/.test(spec.name) || spec.key === "background") return ["r", "g", "b", "a"].slice(0, n);
    if (spec.type === "integers") return spec.parts.map((p) => p.name);
    return ["x", "y", "z", "w"].slice(0, n);
  }

  /** A slider's span for a number of `range` around `v`: the whole range when it is small, else ±4·|v|. */
  function span(range, v, integer) {
    let lo = range.min, hi = range.max;
    if (range.kind === "magnitude_between") lo = -range.max;
    if (hi - lo > 20) {
      const a = Math.max(Math.abs(v), integer ? 16 : 0.25);
      lo = Math.max(lo, integer ? Math.min(range.min, v) : v - 4 * a);
      hi = Math.min(hi, v + 4 * a);
    }
    const step = integer ? 1 : niceStep((hi - lo) / 1000);
    if (range.exclusive_min && lo <= range.min) lo = range.min + step;
    return { lo, hi, step };
  }

  function niceStep(x) {
    const p = Math.pow(10, Math.floor(Math.log10(x)));
    return p * (x / p >= 5 ? 5 : x / p >= 2 ? 2 : 1);
  }

  /** `v` rounded to the slider's step (so TOML gets 0.0125, not 0.012500000000000001). */
  function onStep(v, step) {
    const d = Math.max(0, -Math.floor(Math.log10(step)));
    return Number(v.toFixed(Math.min(12, d + 1)));
  }

  /** One number: a slider (where `range` bounds it) and a text box, calling `changed(value or {raw})`. */
  function numberPart(axis, range, integer, v0, changed, label) {
    let s = span(range, typeof v0 === "number" ? v0 : 0, integer);
    const slider = el("input", { type: "range", min: s.lo, max: s.hi, step: s.step, "aria-label": label });
    const box = el("input", { type: "text", inputmode: "decimal", spellcheck: "false", "aria-label": label + " (value)" });
    let timer = null;
    slider.addEventListener("input", () => {
      const v = integer ? Math.round(Number(slider.value)) : onStep(Number(slider.value), s.step);
      box.value = integer ? String(v) : String(v);
      changed(v);
    });
    box.addEventListener("input", () => {
      clearTimeout(timer);
      timer = setTimeout(() => {
        const t = box.value.trim();
        const n = Number(t);
        const ok = t !== "" && Number.isFinite(n) && (!integer || Number.isInteger(n));
        if (ok) show(n, true);
        changed(ok ? n : { raw: t });
      }, TYPING_DELAY_MS);
    });
    function show(v, keepBox) {
      if (typeof v !== "number") return;
      if (v < Number(slider.min) || v > Number(slider.max)) {
        s = span(range, v, integer);
        Object.assign(slider, { min: s.lo, max: s.hi, step: s.step });
      }
      slider.value = v;
      if (!keepBox && document.activeElement !== box) box.value = String(v);
    }
    const row = el("div", { class: "part" }, el("span", { class: "axis", text: axis || "" }), slider, box);
    return { row, show, slider, box };
  }

  function makeControl(t, spec, vals) {
    const row = el("div", { class: "ctl", "data-key": spec.key, "data-only": spec.only ? spec.only.join(" ") : "" });
    const msg = el("div", { class: "msg", "data-error-for": spec.key });
    const name = el("span", { class: "name", text: spec.name, title: spec.key });
    const c = { spec, table: t, row, msg, set: () => {} };
    const changed = (v) => onControl(c, v);
    const rule = spec.range ? spec.range.rule : spec.min !== undefined ? `in [${spec.min}, ${spec.max}]` : null;
    if (rule) name.append(" ", el("span", { class: "note", text: rule }));
    if (spec.note) row.title = spec.note;
    row.append(name);
    if (spec.type === "number" || spec.type === "integer") {
      const range = spec.range || { kind: "between", min: spec.min, max: spec.max };
      const v0 = typeof vals[spec.key] === "number" ? vals[spec.key] : spec.default ?? 0;
      const part = numberPart(null, range, spec.type === "integer", v0, changed, spec.key);
      row.append(part.row);
      c.set = (v) => part.show(v);
      c.inputs = [part.slider, part.box];
    } else if (spec.type === "numbers" || spec.type === "integers") {
      const n = (spec.default || []).length || 3;
      const axes = axisNames(spec, n);
      const parts = [];
      let current = (Array.isArray(vals[spec.key]) ? vals[spec.key] : spec.default || []).slice();
      for (let i = 0; i < n; i++) {
        const integer = spec.type === "integers";
        const range = integer ? { kind: "between", min: spec.parts[i].min, max: spec.parts[i].max } : spec.range;
        const part = numberPart(axes[i], range, integer, current[i] ?? 0, (v) => {
          if (v && v.raw !== undefined) {
            const raw = current.map((x, j) => (j === i ? v.raw : String(x)));
            changed({ raw: `[${raw.join(", ")}]` });
            return;
          }
          current = current.slice();
          current[i] = v;
          changed(current);
        }, `${spec.key}[${i}]`);
        parts.push(part);
        row.append(part.row);
      }
      c.set = (v) => {
        if (!Array.isArray(v)) return;
        current = v.slice();
        v.forEach((x, i) => parts[i] && parts[i].show(x));
      };
      c.inputs = parts.flatMap((p) => [p.slider, p.box]);
    } else if (spec.type === "choice") {
      const sel = el("select", { "aria-label": spec.key }, ...spec.choices.map((ch) => el("option", { value: ch, text: ch })));
      sel.addEventListener("change", () => changed(sel.value));
      row.append(sel);
      c.set = (v) => { sel.value = v; };
      c.inputs = [sel];
    } else if (spec.type === "flag") {
      const box = el("input", { type: "checkbox", "aria-label": spec.key });
      box.addEventListener("change", () => changed(box.checked));
      row.querySelector(".name").prepend(box, " ");
      c.set = (v) => { box.checked = v === true; };
      c.inputs = [box];
    } else {
      // A file path, a glTF scene or node: typed, as a string unless it is a whole number.
      const box = el("input", { type: "text", class: "wide", spellcheck: "false", placeholder: spec.expects || "", "aria-label": spec.key });
      let timer = null;
      box.addEventListener("input", () => {
        clearTimeout(timer);
        timer = setTimeout(() => changed(/^\d+$/.test(box.value) ? Number(box.value) : box.value), TYPING_DELAY_MS);
      });
      row.append(box);
      c.set = (v) => { if (document.activeElement !== box) box.value = v === undefined ? "" : String(v); };
      c.inputs = [box];
      row.title = spec.expects || "";
    }
    row.append(msg);
    return c;
  }

  function buildControls(vals) {
    const root = $("#controls");
    for (const t of tables()) {
      const fs = el("fieldset", { "data-table": t.name }, el("legend", { text: t.name ? `[${t.name}]` : "top level" }));
      for (const spec of t.keys) {
        const c = makeControl(t, spec, vals);
        controls.push(c);
        fs.append(c.row);
      }
      root.append(fs);
    }
  }

  /** Shows the controls of the chosen variants with `vals`' values (a box being typed in keeps its text). */
  function showValues(vals) {
    for (const c of controls) {
      const vk = variantKey(c.table);
      const applies = c.spec.only === null || (vk && c.spec.only.includes(vals[vk]));
      c.row.hidden = !applies;
      if (applies && c.spec.key in vals && !(vals[c.spec.key] && vals[c.spec.key].raw !== undefined)) c.set(vals[c.spec.key]);
    }
    const ripple = /^ripple-/.test(vals["bump.pattern"]);
    $("#play").disabled = !ripple;
    $("#play-note").textContent = ripple ? "" : "(play animates bump.time of the ripple patterns)";
    if (!ripple && playing) togglePlay();
  }

  /** A control moved. */
  function onControl(c, v) {
    const key = c.spec.key;
    const t = c.table;
    const vk = variantKey(t);
    values = Object.assign({}, values, { [key]: v });
    let text = $("#toml").value;
    if (key === vk) {
      // The other variant's keys go (as --set drops them); the new one's come with the server's answer.
      const names = [];
      for (const k of t.keys) {
        if (k.only && !k.only.includes(v) && !t.keys.some((o) => o.key === k.key && o.only && o.only.includes(v))) {
          delete values[k.key];
          names.push(k.name);
        }
      }
      text = removeFromToml(text, t.name, names);
    }
    const lit = v && v.raw !== undefined ? v.raw : literal(c.spec, v);
    const edited = setInToml(text, t.name, c.spec.name, lit);
    if (edited === null) editorStale = true;
    else $("#toml").value = edited;
    showValues(values);
    change({});
  }

  // ------------------------------------------------------------ errors

  function clearErrors() {
    for (const c of controls) {
      c.msg.textContent = "";
      c.row.classList.remove("bad");
    }
    $("#scene-error").textContent = "";
    $("#toml-error").textContent = "";
  }

  /** A 422: the parser's message next to its key's control and under the editor; the last good images stay. */
  async function showRefusal(r) {
    const text = (await r.text()).trim();
    const key = r.headers.get("X-Bumpmap-Key");
    const at = r.headers.get("X-Bumpmap-At");
    clearErrors();
    const k = key ? decodeURIComponent(key) : null;
    const c = k && controls.find((c) => c.spec.key === k && !c.row.hidden);
    if (c) {
      c.msg.textContent = text;
      c.row.classList.add("bad");
    } else {
      $("#scene-error").textContent = text;
    }
    $("#toml-error").textContent = text;
    $("#toml-error").dataset.at = at ? decodeURIComponent(at) : "";
    setStatus("the scene is refused: the last good images stay");
  }

  function setStatus(text) {
    $("#status").textContent = text;
  }

  // ------------------------------------------------------------ requests

  async function get(path, q) {
    return fetch(`${path}?${q}`, { cache: "no-store" });
  }

  // The pairs come through a Worker (fetch.js): their bodies are read off this thread.
  const fetcher = new Worker("/page/fetch.js");
  const fetching = new Map(); // id → resolve
  let fetchId = 0;
  fetcher.onmessage = (event) => {
    const resolve = fetching.get(event.data.id);
    fetching.delete(event.data.id);
    if (resolve) resolve(event.data);
  };

  /** `get` through the fetcher: {status, headers, bytes (a Uint8Array) or text, sent, firstByte, lastByte}. */
  function getInWorker(path, q) {
    const id = ++fetchId;
    return new Promise((resolve, reject) => {
      fetching.set(id, (answer) => {
        if (answer.error) return reject(new Error(answer.error));
        if (answer.bytes) answer.bytes = new Uint8Array(answer.bytes);
        resolve(answer);
      });
      fetcher.postMessage({ id, url: `${path}?${q}`, timeOrigin: performance.timeOrigin });
    });
  }

  /** A refusal the fetcher brought, as the Response `showRefusal` reads. */
  function refusal(answer) {
    return new Response(answer.text, { status: answer.status, headers: answer.headers });
  }

  /**
   * The page's scene changed (`values`): a new seq. `resolved`: the server's answer for it is already here
   * (the editor posted it).
   */
  function change({ resolved, fromEditor }) {
    if (inFlight >= (playing ? PLAY_AHEAD : 1)) {
      // One pair in flight at a time: the latest state goes when it is back (the GPU renders one frame at a
      // time anyway). Playing, the next time step is asked for while this one is rendered (PLAY_AHEAD), so
      // the server starts it as soon as the GPU is free, not a round trip and a draw later.
      deferred = true;
      clearTimeout(change.timer);
      return;
    }
    deferred = false;
    inFlight++;
    const sets = setsOf(values);
    const s = ++seq;
    const t0 = performance.now();
    const q = query(sets, { client, seq: s });
    changedAt.set(s, t0);
    changedAt.delete(s - 16);
    if (playing) markReferencePending();
    if (resolved) accept(s, sets, resolved, fromEditor);
    // The resolved scene (the controls, links and command line it updates; a refusal's message) is asked for
    // once the pair is in: its answer and the page's work on it then keep off the pair's way to the screen.
    const resolveScene = () => {
      if (resolved || playing) return;
      get("/api/scene", query(sets)).then(async (r) => {
        if (s !== seq) return;
        if (r.status === 422) return showRefusal(r);
        if (r.ok) accept(s, sets, await r.json(), false);
      }).catch(() => {});
    };
    // Once the pair is here the next state may go: the server renders it while this pair is drawn
    // (playing: the next frame; else a change made meanwhile).
    let answered = false;
    const done = () => {
      if (answered) return;
      answered = true;
      inFlight--;
      if (playing) setTimeout(playStep, 0);
      else if (deferred) change({});
    };
    // Both conventions in one answer, as raw RGBA (what `bumpmap render` writes, unencoded): no PNG to
    // decode on the page's thread, one request, both frames in flight on the GPU at once.
    getInWorker("/render.rgba", `convention=both&${q}`).then(async (r) => {
      if (r.status === 422 && playing) await showRefusal(refusal(r));
      if (!r.bytes) {
        // 409: superseded (the newer change asks); 422: shown by /api/scene's answer.
        done();
        if (r.status !== 409) resolveScene();
        return;
      }
      const timing = r.headers["server-timing"];
      const [w, h] = [Number(r.headers["x-width"]), Number(r.headers["x-height"])];
      const bytes = r.bytes;
      const tFetched = performance.now();
      done();
      measure.requests.push(Object.assign(serverTiming(timing), {
        endpoint: "/render.rgba", fetch: r.lastByte - r.sent, first_byte: r.firstByte - r.sent, body: r.lastByte - r.firstByte,
      }));
      if (measure.requests.length > 1000) measure.requests.shift();
      const n = w * h * 4;
      if (bytes.length !== 2 * n) throw new Error(`/render.rgba: ${bytes.length} bytes for two ${w} × ${h} images`);
      pairArrived(s, V.imageOfRgba(w, h, bytes.subarray(0, n)), V.imageOfRgba(w, h, bytes.subarray(n)), timing, tFetched, r);
      resolveScene();
    }).catch((e) => {
      done();
      setStatus(`the pair of change ${s}: ${e.message}`);
    });
    if (playing && inFlight < PLAY_AHEAD) setTimeout(playStep, 0);
    clearTimeout(change.timer);
    if (!playing) change.timer = setTimeout(() => fetchReference(s, q), REFERENCE_DELAY_MS);
  }

  /** The server accepted the scene of seq `s`. */
  function accept(s, sets, scene, fromEditor) {
    if (s !== seq) return;
    clearErrors();
    if (referenceOf !== scene.sha256) markReferencePending();
    good = { sets, scene };
    const vals = parseResolved(scene.toml);
    // The server's values (raw text it accepted becomes its value), unless the controls moved on since.
    if (!deferred) {
      values = vals;
      showValues(vals);
    }
    if (editorStale && !fromEditor) {
      $("#toml").value = scene.toml;
      editorStale = false;
    }
    $("#summary").textContent = `${scene.name}: ${scene.summary}`;
    $("#warnings").textContent = (scene.warnings || []).join("\n");
    writeUrl();
    showCommand();
    showLinks();
  }

  /** `Server-Timing` as {name: ms}. */
  function serverTiming(header) {
    const out = {};
    for (const m of (header || "").matchAll(/([a-z]+);dur=([\d.]+)/g)) out[m[1]] = Number(m[2]);
    return out;
  }

  /** The pair of seq `s` arrived (both images), `tFetched` when its bytes were in: on screen unless a later one is. */
  function pairArrived(s, local, eye, timing, tFetched, net) {
    if (s <= shownPair) return;
    shownPair = s;
    viewer.setImage("surface-local", local);
    viewer.setImage("eye", eye);
    justShown = s;
    const t0 = changedAt.get(s);
    if (t0 !== undefined) {
      justShownParts = { fetched: tFetched - t0, decoded: performance.now() - t0 };
      if (net.sent) Object.assign(justShownParts, { requested: net.sent - t0, first_byte: net.firstByte - t0 });
    }
    const t = serverTiming(timing);
    pairTiming = t.render !== undefined ? `server: both rendered in ${Math.round(t.render)} ms` : "";
  }
  const PLAY_AHEAD = 2; // pairs asked for at once while playing: the one drawn next, and the one after it
  let inFlight = 0; // pairs asked for and not yet answered
  let deferred = false; // the scene changed meanwhile
  let pairTiming = "";

  /** Called by the viewer after each frame it draws: a pair that just went on screen is timed here. */
  function ondraw(pending) {
    if (justShown && changedAt.has(justShown)) {
      const now = performance.now();
      const ms = now - changedAt.get(justShown);
      measure.latencies.push(ms);
      measure.frames.push(now);
      if (justShownParts) measure.parts.push(Object.assign(justShownParts, { drawn: ms }));
      justShown = null;
      justShownParts = null;
      setStatus(`new pair on screen ${ms.toFixed(0)} ms after the change (${pairTiming})` +
        (pending ? " · reference pending" : ""));
    }
    $("#viewer").dataset.seq = shownPair;
  }

  let referenceOf = null; // the identity of the scene whose reference is shown
  function markReferencePending() {
    referenceOf = null;
    if (viewer.images.get("reference") !== null) viewer.setImage("reference", null);
    for (const p of pairs) if (viewer.heatmaps.get(p.id) !== null) viewer.setHeatmap(p.id, null);
    viewer.setSt(null);
    $("#metrics-box").classList.add("pending");
    $("#metrics-note").textContent = "pending…";
    $("#viewer").dataset.reference = "pending";
  }

  /** The reference, metrics, heatmaps and (s, t) of seq `s`, once it is still the latest. */
  async function fetchReference(s, q) {
    if (s !== seq || playing) return;
    const ok = (r) => {
      if (!r.ok) throw new Error(String(r.status));
      return r;
    };
    const png = (r) => r.arrayBuffer().then((b) => V.decodePng(new Uint8Array(b)));
    try {
      const [ref, metrics, maps, st] = await Promise.all([
        get("/reference.png", q).then(ok).then(png),
        get("/metrics.json", q).then(ok).then((r) => r.json()),
        Promise.all(pairs.map((p) => get("/heatmap.png", `pair=${p.id.replaceAll("_", "-")}&${q}`).then(ok).then(png))),
        get("/st.bin", q).then(ok).then(async (r) => ({
          width: Number(r.headers.get("X-Width")),
          height: Number(r.headers.get("X-Height")),
          data: new Float32Array(await r.arrayBuffer()),
        })),
      ]);
      if (s !== seq) return;
      referenceOf = metrics.scene.sha256;
      viewer.setImage("reference", ref);
      pairs.forEach((p, i) => {
        const m = metrics[p.id];
        p.note = m ? `max ${m.max_abs.toFixed(1)} · mean ${m.mean_abs.toFixed(2)}` : null;
        viewer.setHeatmap(p.id, maps[i]);
      });
      viewer.setSt(st);
      const table = $("#metrics-table");
      table.textContent = "";
      table.append(V.metricsTable(metrics, pairs));
      $("#metrics-box").classList.remove("pending");
      $("#metrics-note").textContent = "the numbers of compare's metrics.json for this scene";
      $("#viewer").dataset.reference = "ready";
      setStatus($("#status").textContent.replace(" · reference pending", "") + " · reference ready");
      $("#viewer").dataset.referenceSeq = s;
    } catch (e) {
      // 409: a later change superseded it; 422: the scene's message is shown.
    }
  }

  // ------------------------------------------------------------ the editor

  let editorTimer = null;
  function onEditor() {
    clearTimeout(editorTimer);
    $("#editor-state").textContent = "(editing…)";
    editorTimer = setTimeout(async () => {
      const text = $("#toml").value;
      const s = ++seq; // the editor's post is a state of its own; change() takes the next seq
      const r = await fetch("/api/scene", { method: "POST", body: text, cache: "no-store" });
      if (s !== seq) return;
      $("#editor-state").textContent = "";
      if (r.status === 422) return showRefusal(r);
      if (!r.ok) return;
      const scene = await r.json();
      values = parseResolved(scene.toml);
      editorStale = false;
      change({ resolved: scene, fromEditor: true });
    }, EDITOR_DELAY_MS);
  }

  // ------------------------------------------------------------ URL, links, command, download

  function writeUrl() {
    clearTimeout(writeUrl.timer);
    writeUrl.timer = setTimeout(() => {
      if (!good) return;
      const q = new URLSearchParams();
      for (const s of good ? good.sets : []) q.append("set", s);
      const v = viewer.getState();
      q.set("view", v.mode);
      for (const k of ["zoom", "cx", "cy", "swipe"]) if (Number.isFinite(v[k])) q.set(k, String(+v[k].toFixed(4)));
      q.set("a", v.a);
      q.set("b", v.b);
      q.set("blink", v.blink);
      history.replaceState(null, "", location.pathname + location.search + "#" + q.toString());
    }, 100);
  }

  function shellWord(s) {
    return /^[A-Za-z0-9_.,=+:\/-]+$/.test(s) ? s : `'${s.replaceAll("'", "'\\''")}'`;
  }

  /** `bumpmap compare` of this view: the server's scene file, its own --sets, then the page's. */
  function showCommand() {
    if (!good) return;
    const words = ["bumpmap", "compare"];
    if (server.file) words.push(shellWord(server.file));
    for (const s of [...(server.sets || []), ...good.sets]) words.push("--set", shellWord(s.replace(/="([^"\\]*)"$/, (m, v) => (/^[a-z0-9-]+$/.test(v) ? "=" + v : m))));
    words.push("-o", "compare-out/");
    const cmd = words.join(" ");
    $("#command").textContent = cmd;
    $("#command").dataset.command = cmd;
    $("#command").title = `run in ${server.folder}`;
  }

  function showLinks() {
    if (!good) return;
    const q = query(good.sets);
    const amp = q ? "&" + q : "";
    const links = [
      ["surface-local.png", `/render.png?convention=surface-local${amp}`],
      ["eye.png", `/render.png?convention=eye${amp}`],
      ["reference.png", `/reference.png${q ? "?" + q : ""}`],
      ...pairs.map((p) => [`heatmap-${p.id.replaceAll("_", "-")}.png`, `/heatmap.png?pair=${p.id.replaceAll("_", "-")}${amp}`]),
      ["metrics.json", `/metrics.json${q ? "?" + q : ""}`],
    ];
    const box = $("#links");
    box.textContent = "";
    for (const [name, href] of links) box.append(el("a", { href, target: "_blank", "data-link": name, text: name }));
  }

  async function download() {
    if (!good) return;
    const r = await get("/api/scene", query(good.sets));
    if (!r.ok) return;
    const scene = await r.json();
    const a = el("a", { href: URL.createObjectURL(new Blob([scene.toml], { type: "application/toml" })), download: "scene.toml" });
    document.body.append(a);
    a.click();
    a.remove();
  }

  // ------------------------------------------------------------ play

  let playLast = 0;
  function togglePlay() {
    playing = !playing;
    $("#play").setAttribute("aria-pressed", String(playing));
    $("#play").textContent = playing ? "❚❚ pause" : "▶ play";
    if (playing) {
      playLast = performance.now();
      measure.frames = [];
      requestAnimationFrame(playStep);
    } else {
      change({}); // the still scene: its reference, its URL
    }
  }

  /** One step of the animation: bump.time advances by the time since the last pair (1 unit a second). */
  function playStep() {
    if (!playing) return;
    const now = performance.now();
    const c = controls.find((c) => c.spec.key === "bump.time" && !c.row.hidden);
    if (!c) return;
    const t = Number(values["bump.time"]) || 0;
    const next = Number((t + (now - playLast) / 1000).toFixed(3));
    playLast = now;
    values = Object.assign({}, values, { "bump.time": next });
    c.set(next);
    const edited = setInToml($("#toml").value, "bump", "time", float(next));
    if (edited !== null) $("#toml").value = edited;
    change({});
  }

  // ------------------------------------------------------------ start

  const pairs = [
    ["surface_local_vs_reference", "surface-local", "reference", "local − ref", "surface-local vs reference"],
    ["eye_vs_reference", "eye", "reference", "eye − ref", "eye vs reference"],
    ["surface_local_vs_eye", "surface-local", "eye", "local − eye", "surface-local vs eye"],
  ].map(([id, a, b, short, title]) => ({ id, a, b, short, title, label: `|${a} − ${b}|`, computed: false, note: null }));

  async function start() {
    const [s, scale] = await Promise.all([fetch("/api/schema").then((r) => r.json()), fetch("/api/heatmap-scale").then((r) => r.json())]);
    schema = s;
    server = await fetch("/api/scene").then((r) => r.json());
    base = parseResolved(server.toml);
    viewer = new V.Viewer($("#viewer"), {
      images: [
        { id: "surface-local", label: "surface-local (Orange Book)", short: "surface-local", side: true },
        { id: "eye", label: "eye (per-fragment normal)", short: "eye", side: true },
        { id: "reference", label: "exact reference (CPU, f64)", short: "reference", side: true },
      ],
      pairs,
      modes: [
        { id: "side", label: "side by side", kind: "side" },
        { id: "swipe", label: "swipe", kind: "swipe" },
        { id: "blink", label: "blink (1, 2, 3)", kind: "blink" },
        { id: "heatmap", label: "heatmaps", kind: "heatmap" },
      ],
      scale,
      onchange: writeUrl,
      ondraw,
    });
    viewer.setImage("surface-local", null);
    viewer.setImage("eye", null);
    $("#toml").addEventListener("input", onEditor);
    $("#play").addEventListener("click", togglePlay);
    $("#download").addEventListener("click", download);
    $("#copy").addEventListener("click", () => navigator.clipboard && navigator.clipboard.writeText($("#command").textContent));

    // The URL's state: its sets on the server's scene, and the view.
    const sets = params.getAll("set");
    let scene = server;
    if (sets.length) {
      const r = await get("/api/scene", query(sets));
      if (r.ok) scene = await r.json();
      else await showRefusal(r);
    }
    values = parseResolved(scene.toml);
    buildControls(values);
    $("#toml").value = scene.toml;
    showValues(values);
    const view = {};
    if (params.get("view")) view.mode = params.get("view");
    for (const k of ["zoom", "cx", "cy", "swipe", "blink"]) if (params.has(k)) view[k] = Number(params.get(k));
    for (const k of ["a", "b"]) if (params.has(k)) view[k] = params.get(k);
    viewer.setState(view);
    change({});
  }

  window.bumpmapPage = { measure, setsOf: () => setsOf(values), values: () => values, get seq() { return seq; }, get shownPair() { return shownPair; } };
  start().catch((e) => {
    setStatus("error: " + e.message);
    $("#status").dataset.status = "error";
    throw e;
  });
})();
