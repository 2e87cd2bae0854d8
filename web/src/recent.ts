// The Recent menu: the designs kept in this browser (most recently edited first, with their
// picture and counts); a click opens one. The store and what opening does are persistence.ts's.

import type { App } from "./app.js";
import { $ } from "./dom.js";
import { RECENT_SHOWN } from "./persistence.js";
import { afterChange } from "./panels.js";

/** "3 minutes ago", "yesterday"… for the Recent menu. */
function ago(t: number): string {
  const s = Math.max(0, (Date.now() - t) / 1000);
  if (s < 60) return "just now";
  if (s < 3600) return `${Math.floor(s / 60)} min ago`;
  if (s < 86400) return `${Math.floor(s / 3600)} h ago`;
  return new Date(t).toLocaleDateString();
}

export function wireRecent(app: App): void {
  const designs = app.designs;
  const menu = $("recent-menu");
  const list = $("recent-list");
  const close = () => (menu.hidden = true);
  const fill = () => {
    list.replaceChildren();
    const rows = designs.store.list().slice(0, RECENT_SHOWN);
    $("recent-empty").hidden = rows.length > 0;
    rows.forEach((m, i) => {
      const li = document.createElement("li");
      const b = document.createElement("button");
      b.dataset.testid = `recent-${i + 1}`;
      if (m.id === designs.current) b.classList.add("current");
      const pic = document.createElement("img");
      pic.alt = "";
      if (m.thumb) pic.src = m.thumb;
      const text = document.createElement("span");
      const name = document.createElement("strong");
      name.textContent = m.name;
      const detail = document.createElement("small");
      const pending = designs.pending?.id === m.id ? " · waiting for its mesh" : "";
      detail.textContent = `${m.strokes} stroke${m.strokes === 1 ? "" : "s"} · ${m.features} feature${m.features === 1 ? "" : "s"} · ${ago(m.updated)}${pending}`;
      text.append(name, detail);
      b.append(pic, text);
      b.addEventListener("click", () => {
        close();
        if (m.id === designs.current) return;
        void designs.open(m.id, true).then(() => afterChange(app));
      });
      li.append(b);
      list.append(li);
    });
  };
  $("recent").addEventListener("click", (e) => {
    e.stopPropagation();
    if (menu.hidden) fill();
    menu.hidden = !menu.hidden;
  });
  document.addEventListener("pointerdown", (e) => {
    if (!menu.hidden && !menu.contains(e.target as Node) && e.target !== $("recent")) close();
  });
  window.addEventListener("keydown", (e) => {
    if (e.key === "Escape") close();
  });
}
