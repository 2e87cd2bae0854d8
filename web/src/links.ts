// Share links: Share puts the design into the address as a short link (#z=: the compact binary
// form of crates/editor/src/link.rs, base64url, made in Rust) and copies it; a link pasted into
// this tab's address bar opens as a design of its own. Links of the older form (#s=: the session
// JSON, deflate-raw + base64url) open as before. Decoding and which design a link opens are
// persistence.ts's.

import type { App } from "./app.js";
import { $ } from "./dom.js";
import { isLink } from "./persistence.js";

function shareLink(app: App): Promise<string> {
  return Promise.resolve(`${location.origin}${location.pathname}${location.search}#${app.h.share_link()}`);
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
    if (isLink(location.hash)) void app.designs.openLink(location.hash);
  });
}
