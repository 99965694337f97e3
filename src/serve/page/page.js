// The placeholder page: both conventions and the reference of the server's scene.
// The token came in the page's URL and is kept in a cookie the images send back.
"use strict";
const client = "page-" + Math.random().toString(36).slice(2, 10);
const show = async (id, path) => {
  const start = performance.now();
  const r = await fetch(path + (path.includes("?") ? "&" : "?") + "client=" + client + "&seq=1");
  if (!r.ok) {
    document.getElementById("error").textContent = await r.text();
    return;
  }
  const img = document.getElementById(id);
  img.src = URL.createObjectURL(await r.blob());
  img.classList.remove("pending");
  img.title = `${(performance.now() - start).toFixed(1)} ms (${r.headers.get("Server-Timing")})`;
};
fetch("/api/scene").then((r) => r.json()).then((s) => {
  document.getElementById("scene").textContent = `${s.name}: ${s.summary}`;
});
show("surface-local", "/render.png?convention=surface-local");
show("eye", "/render.png?convention=eye");
show("reference", "/reference.png");
fetch("/metrics.json?client=" + client + "&seq=1").then((r) => r.json()).then((m) => {
  const rows = ["surface_local_vs_reference", "eye_vs_reference", "surface_local_vs_eye"].map(
    (k) => `${k.padEnd(28)} max ${m[k].max_abs.toFixed(1)}  mean ${m[k].mean_abs.toFixed(3)} levels`);
  document.getElementById("metrics").textContent = rows.join("\n");
});
