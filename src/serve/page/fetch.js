/* The page's fetcher, a Worker (`bumpmap serve` serves it as /page/fetch.js): it fetches the pairs of
 * conventions (/render.rgba) off the page's thread, so the 2 MB body of a 512² pair is read as fast as
 * it arrives whatever the page is busy with (a fetch of the page itself reads its body on the page's
 * thread), and hands the bytes over without a copy (a transferred ArrayBuffer).
 *
 * In: {id, url}. Out: {id, status, headers: {name: value}, bytes (ArrayBuffer, ok answers) or text
 * (others), sent, firstByte, lastByte: the request's resource timing on the page's clock}.
 */
"use strict";
const HEADERS = ["server-timing", "x-width", "x-height", "x-images", "x-bumpmap-key", "x-bumpmap-at"];

self.onmessage = async (event) => {
  const { id, url } = event.data;
  try {
    const r = await fetch(url, { cache: "no-store" });
    const headers = {};
    for (const h of HEADERS) if (r.headers.has(h)) headers[h] = r.headers.get(h);
    const out = { id, status: r.status, headers };
    if (r.ok) out.bytes = await r.arrayBuffer();
    else out.text = await r.text();
    const timing = performance.getEntriesByName(r.url).pop();
    performance.clearResourceTimings();
    if (timing) {
      // This worker's clock starts later than the page's: both are given on the page's.
      const shift = performance.timeOrigin - event.data.timeOrigin;
      Object.assign(out, {
        sent: timing.startTime + shift,
        firstByte: timing.responseStart + shift,
        lastByte: timing.responseEnd + shift,
      });
    }
    self.postMessage(out, out.bytes ? [out.bytes] : []);
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message || e) });
  }
};
