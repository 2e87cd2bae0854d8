// Share links: Share packs the session into the address (#s= deflate-raw + base64url) and copies
// it; a link pasted into this tab's address bar opens as a design of its own. Decoding and which
// design a link opens are persistence.ts's.

import type { App } from "./app.js";
import { $ } from "./dom.js";
import { pipe, toBase64Url } from "./persistence.js";

async function shareLink(app: App): Promise<string> {
  const json = new TextEncoder().encode(app.h.session_json());
  const packed = await pipe(json, new CompressionStream("deflate-raw"), 64 << 20);
  return `${location.origin}${location.pathname}${location.search}#s=${toBase64Url(packed)}`;
}

/** The Share button and its box. */
export function wireShare(app: App): void {
  $("share").addEventListener("click", () => {
    void shareLink(app).then(async (url) => {
      history.replaceState(null, "", url);
      // Opening this link again (a reload) opens this design, not a copy of it.
      app.designs.shared(new URL(url).hash);
      $<HTMLInputElement>("share-url").value = url;
      $("share-box").hidden = false;
      try {
        await navigator.clipboard.writeText(url);
        $("share-note").textContent = "Link copied to the clipboard.";
      } catch {
        $("share-note").textContent = "Copy the link:";
      }
    });
  });
  $("share-close").addEventListener("click", () => ($("share-box").hidden = true));
}

/** A link pasted into this tab's address bar opens as a design of its own. */
export function watchLinks(app: App): void {
  window.addEventListener("hashchange", () => {
    if (location.hash.startsWith("#s=")) void app.designs.openLink(location.hash);
  });
}
