// Which design the page shows and where its autosave goes. Opening a link, a session file or a
// mesh starts (or reopens) a design of its own: it never writes another design's slot. The page
// without a link opens the design edited last. See designs.ts for the store itself.

import { check_saved, empty_history, short_link_session, trim_history, type Handle } from "./pkg/streamform_web.js";
import { openMesh } from "./reader_client.js";
import { DesignStore, newId, textHash, type DesignMeta, type MeshRef } from "./designs.js";

/** What the controller needs of the page around it. */
export interface PageUi {
  error(message: string): void;
  clear(): void;
  info(json: string): void;
  /** Refreshes the panels after the document changed (without saving: the controller saves). */
  refresh(): void;
  /** Runs slow work with the progress indicator. */
  progress<T>(label: string, work: () => T | Promise<T>): Promise<T>;
}

/** A design waiting for its mesh: opened once the designer opens that file. */
interface Pending {
  id: string;
  session: string;
  history: string;
  mesh: MeshRef;
}

const OLD_AUTOSAVE_KEY = "streamform.autosave.v1";
/** Designs the Recent menu shows (all stay in the store). */
export const RECENT_SHOWN = 20;
/** Designs on meshes with more triangles than this get no picture in Recent (see `frameDrawn`). */
const THUMB_MAX_TRIANGLES = 300_000;

/** An error's message as a clause to go inside a sentence (no closing period of its own). */
function errorText(e: unknown): string {
  return (e instanceof Error ? e.message : String(e)).trim().replace(/\.+$/, "");
}

/** The part of a session JSON that is the design itself (the camera left out). */
function contentKey(session: string): string {
  try {
    const v = JSON.parse(session) as Record<string, unknown>;
    delete v.view;
    return JSON.stringify(v);
  } catch {
    return session;
  }
}

function counts(session: string): { strokes: number; features: number; mesh: MeshRef } {
  try {
    type Design = { strokes?: unknown[]; features?: unknown[] };
    const v = JSON.parse(session.replace(/^\uFEFF/, "")) as Design & { patches?: Design[]; mesh?: Partial<MeshRef> };
    const mesh = v.mesh ?? {};
    // A design of several patches (session version 2) counts every patch's.
    const designs: Design[] = Array.isArray(v.patches) ? v.patches : [v];
    const count = (k: "strokes" | "features") =>
      designs.reduce((n, d) => n + (Array.isArray(d?.[k]) ? (d[k] as unknown[]).length : 0), 0);
    return {
      strokes: count("strokes"),
      features: count("features"),
      mesh: { name: String(mesh.name ?? ""), hash: String(mesh.hash ?? ""), builtin: mesh.builtin === true },
    };
  } catch {
    return { strokes: 0, features: 0, mesh: { name: "", hash: "", builtin: false } };
  }
}

/** An undo history with no steps (a design opened from a file or a link starts with it). */
export function emptyHistory(): string {
  return empty_history();
}

export class Designs {
  readonly store = new DesignStore();
  /** The design shown: its autosave goes to this slot. */
  current = newId();
  /** The design a Demo or Open replaced (Undo right after goes back to it). */
  previous: string | null = null;
  /** The design content last saved (or opened) in the current slot; null: nothing yet. */
  private baseline: string | null = null;
  /** Whether the current design was just opened (its next save is not an edit). */
  private opened = false;
  private origin: string | null = null;
  pending: Pending | null = null;
  /** The slot whose picture the next drawn frame gives. */
  private thumbFor: string | null = null;
  private warned = false;

  constructor(
    private readonly h: Handle,
    private readonly ui: PageUi,
  ) {}

  /** Opens the store, takes over an old single-slot autosave, then the link or the last design. */
  async start(fragment: string): Promise<void> {
    const problem = await this.store.open();
    if (problem) this.ui.error(`The browser's storage cannot be used (${problem}): designs are kept for this visit only. Use Save to keep one in a file.`);
    await this.migrate();
    const nav = performance.getEntriesByType("navigation")[0] as PerformanceNavigationTiming | undefined;
    if (isLink(fragment) && (await this.openLink(fragment, nav?.type === "reload"))) return;
    const last = this.store.lastEdited();
    if (last) await this.open(last.id, false);
  }

  /** An autosave of the one-slot kind (earlier versions) becomes a design of its own. */
  private async migrate(): Promise<void> {
    let saved: string | null = null;
    try {
      saved = localStorage.getItem(OLD_AUTOSAVE_KEY);
    } catch {
      return;
    }
    if (!saved) return;
    try {
      const a = JSON.parse(saved) as { session: string; history: string };
      await this.createSlot(newId(), a.session, a.history, null, true);
      localStorage.removeItem(OLD_AUTOSAVE_KEY);
    } catch (e) {
      this.ui.error(`The autosave of an earlier version could not be kept (${errorText(e)}); it stays in the browser's storage.`);
    }
  }

  /** Writes a slot for a design that is not open (a link on a missing mesh, a migrated autosave). */
  private async createSlot(id: string, session: string, history: string, origin: string | null, edited: boolean): Promise<DesignMeta> {
    const c = counts(session);
    const now = Date.now();
    const meta: DesignMeta = {
      id,
      name: c.mesh.name || "design",
      mesh: c.mesh,
      strokes: c.strokes,
      features: c.features,
      updated: now,
      created: now,
      thumb: null,
      origin,
    };
    await this.store.save(meta, { session, history }, edited, check_saved);
    return meta;
  }

  /**
   * Opens a share link's session (`fragment` is the JSON text's link form, decoded by `decode`).
   * A link opened before reopens its design (with the edits made since); a new one starts a
   * design. A link that cannot be read gives a message and changes nothing.
   */
  async openLink(fragment: string, reload = false): Promise<boolean> {
    const origin = textHash(fragment);
    const known = this.store.byOrigin(origin);
    // A reload shows the design as it was edited since; elsewhere a link edited since opens anew.
    if (known && (reload || known.updated === known.created) && (await this.open(known.id, false))) return true;
    let json: string;
    try {
      json = await decodeLink(fragment);
      check_saved(json, emptyHistory());
    } catch (e) {
      this.ui.error(`This share link could not be opened: ${errorText(e)}. Your designs are unchanged.`);
      return false;
    }
    return this.openSession(json, emptyHistory(), origin, false);
  }

  /** Opens a session (a link's or a file's) as a new design. */
  async openSession(json: string, history: string, origin: string | null, edited: boolean): Promise<boolean> {
    const c = counts(json);
    const id = newId();
    if (!c.mesh.builtin && c.mesh.hash && !(await this.haveMesh(c.mesh))) {
      // Kept as a design of its own until its mesh is opened.
      try {
        await this.createSlot(id, json, history, origin, false);
      } catch (e) {
        this.ui.error(`This design could not be kept: ${errorText(e)}`);
        return false;
      }
      this.pending = { id, session: json, history, mesh: c.mesh };
      this.ui.error(`This design was made on ${c.mesh.name || "another mesh"}, which this browser has not opened. Choose Open… and pick ${c.mesh.name || "that file"}: the design is kept in Recent until then.`);
      this.ui.refresh();
      return false;
    }
    if (!(await this.switchMesh(c.mesh))) return false;
    try {
      this.h.restore_autosave(json.replace(/^\uFEFF/, ""), history);
    } catch (e) {
      this.ui.error(errorText(e));
      this.ui.refresh();
      return false;
    }
    this.enter(id, origin, !edited);
    this.ui.clear();
    this.ui.refresh();
    return true;
  }

  /** Opens design `id` from its slot; false (with a message) when it cannot be. */
  async open(id: string, asStep: boolean): Promise<boolean> {
    const meta = this.store.get(id);
    const body = meta && (await this.store.body(id));
    if (!meta || !body) {
      this.ui.error("That design is no longer in the browser's storage.");
      return false;
    }
    if (!meta.mesh.builtin && meta.mesh.hash && !(await this.haveMesh(meta.mesh))) {
      this.pending = { id, session: body.session, history: body.history, mesh: meta.mesh };
      this.ui.error(`This design was made on ${meta.mesh.name || "a mesh"}, which is not kept in this browser. Choose Open… and pick ${meta.mesh.name || "that file"} to go on with it.`);
      return false;
    }
    if (!(await this.switchMesh(meta.mesh))) return false;
    const before = this.current;
    try {
      this.h.restore_autosave(body.session, body.history);
    } catch (e) {
      this.ui.error(`The design could not be opened (${errorText(e)}); the one shown is unchanged.`);
      this.ui.refresh();
      return false;
    }
    if (asStep) this.previous = before;
    this.enter(id, meta.origin, true);
    this.ui.refresh();
    return true;
  }

  private enter(id: string, origin: string | null, opened: boolean): void {
    this.current = id;
    this.origin = origin;
    this.baseline = null;
    this.opened = opened;
    // A design waiting for its mesh keeps waiting while others are shown.
    if (this.pending?.id === id) this.pending = null;
  }

  /** Whether the mesh is open now or kept in the store. */
  private async haveMesh(mesh: MeshRef): Promise<boolean> {
    if (this.currentMesh().hash === mesh.hash) return true;
    return (await this.store.mesh(mesh.hash)) !== undefined;
  }

  private currentMesh(): MeshRef {
    return JSON.parse(this.h.mesh_ref()) as MeshRef;
  }

  /** Opens the kept mesh a design was made on, unless it is open (the built-in model switches itself). */
  private async switchMesh(mesh: MeshRef): Promise<boolean> {
    if (mesh.builtin || !mesh.hash || this.currentMesh().hash === mesh.hash) return true;
    const kept = await this.store.mesh(mesh.hash);
    if (!kept) return false;
    try {
      const json = await this.ui.progress(`Opening ${kept.name}…`, () => openMesh(this.h, kept.name, kept.bytes));
      this.ui.info(json);
      return true;
    } catch (e) {
      this.ui.error(`Could not open the kept ${kept.name}: ${errorText(e)}`);
      return false;
    }
  }

  /**
   * A new design replaced the shown one (Demo, or a mesh opened): it gets its own slot, and Undo
   * right after goes back to the one it replaced; a design that waited for this mesh opens instead.
   * All of that happens before the returned promise's first await, so the caller shows and saves
   * the design at once; keeping a mesh file's bytes for later (an IndexedDB write) goes on after.
   */
  async started(meshBytes: Blob | null): Promise<void> {
    this.previous = this.store.get(this.current) ? this.current : this.previous;
    this.enter(newId(), null, false);
    const mesh = this.currentMesh();
    const p = this.pending;
    if (p && p.mesh.hash === mesh.hash) {
      try {
        this.h.restore_autosave(p.session.replace(/^\uFEFF/, ""), p.history);
        const meta = this.store.get(p.id);
        this.enter(p.id, meta?.origin ?? null, true);
        this.ui.clear();
      } catch (e) {
        this.ui.error(errorText(e));
      }
    }
    this.ui.refresh();
    this.save();
    if (!meshBytes || mesh.builtin) return;
    // After the caller's first frame (a Blob is stored without copying it on the page's thread).
    await new Promise((r) => setTimeout(r, 0));
    await this.store.keepMesh(mesh.hash, mesh.name, meshBytes);
  }

  /** Undo with nothing left to undo in this design: back to the design it replaced. */
  async undoAcross(): Promise<boolean> {
    const prev = this.previous;
    if (!prev || !this.store.get(prev)) return false;
    this.previous = null;
    return this.open(prev, false);
  }

  /** The link the design was shared as: reopening it opens this design. */
  shared(fragment: string): void {
    this.origin = textHash(fragment);
    void this.store.updateMeta(this.current, { origin: this.origin });
  }

  /** Saves the shown design in its slot (after every change; a camera move alone is no edit). */
  save(): void {
    const state = JSON.parse(this.h.design_state()) as { solving: boolean; strokes: number; features: number; has_region: boolean };
    // While an edit waits for the worker the document is the one before it.
    if (state.solving) return;
    const session = this.h.session_json();
    const key = contentKey(session);
    const id = this.current;
    const old = this.store.get(id);
    const mesh = this.currentMesh();
    const empty = state.strokes === 0 && state.features === 0 && !state.has_region;
    if (!old && empty && mesh.builtin) return;
    // The first save after opening a design is not an edit; a new design's first one is.
    const edited = this.opened ? false : this.baseline === null ? true : key !== this.baseline;
    if (old && key === this.baseline && old.mesh.hash === mesh.hash) {
      // Only the camera changed: the slot keeps its time.
      if (this.lastSession.get(id) !== session) void this.write(old, session, false);
      return;
    }
    this.baseline = key;
    this.opened = false;
    const now = Date.now();
    const meta: DesignMeta = {
      id,
      name: mesh.name || "design",
      mesh,
      strokes: state.strokes,
      features: state.features,
      updated: edited || !old ? now : old.updated,
      created: old?.created ?? now,
      thumb: old?.thumb ?? null,
      origin: this.origin,
    };
    void this.write(meta, session, edited);
  }

  /** The session text last written to each slot. */
  private lastSession = new Map<string, string>();

  private async write(meta: DesignMeta, session: string, edited: boolean): Promise<void> {
    let history = this.h.history_json();
    for (;;) {
      try {
        await this.store.save(meta, { session, history }, edited, check_saved);
        this.lastSession.set(meta.id, session);
        this.warned = false;
        // A picture needs the canvas drawn anew (its back buffer is gone after compositing); a
        // big mesh gets none (see frameDrawn), so it is not redrawn for one either: on a software
        // rasterizer that extra frame stalls the page for seconds.
        if (this.h.triangle_count() <= THUMB_MAX_TRIANGLES) {
          this.thumbFor = meta.id;
          this.h.invalidate();
        }
        return;
      } catch (e) {
        // Too big for the storage: the oldest undo steps (and farthest redo steps) go first.
        const full = (e instanceof DOMException && e.name === "QuotaExceededError") || /quota|full|space/i.test(errorText(e));
        const trimmed = full ? trim_history(history) : undefined;
        if (trimmed !== undefined) {
          history = trimmed;
          continue;
        }
        // The next change tries the whole design again.
        if (this.current === meta.id) this.baseline = null;
        if (!this.warned) {
          this.warned = true;
          this.ui.error(`This design could not be saved in the browser (${errorText(e)}); the last saved version is kept. Use Save to keep it in a file.`);
        }
        return;
      }
    }
  }

  /** After a frame was drawn: a picture for the design just saved. */
  frameDrawn(canvas: HTMLCanvasElement): void {
    const id = this.thumbFor;
    if (!id || id !== this.current) return;
    this.thumbFor = null;
    // Reading the canvas back waits for the frame to be rasterized: on a big mesh with a software
    // rasterizer that stalls the page for seconds, so such a design is listed by its name alone
    // (the mesh may have changed since the save asked for the picture).
    if (this.h.triangle_count() > THUMB_MAX_TRIANGLES) return;
    try {
      const c = document.createElement("canvas");
      c.width = 96;
      c.height = 64;
      const g = c.getContext("2d");
      if (!g) return;
      const s = Math.min(canvas.width / c.width, canvas.height / c.height);
      const w = c.width * s;
      const hgt = c.height * s;
      g.drawImage(canvas, (canvas.width - w) / 2, (canvas.height - hgt) / 2, w, hgt, 0, 0, c.width, c.height);
      void this.store.updateMeta(id, { thumb: c.toDataURL("image/jpeg", 0.7) });
    } catch {
      // No picture: the list shows the name alone.
    }
  }

  /** The designs as the test hook reports them, most recently edited first. */
  recent(): { id: string; name: string; mesh: string; strokes: number; features: number; updated: number; current: boolean }[] {
    return this.store.list().map((m) => ({
      id: m.id,
      name: m.name,
      mesh: m.mesh.name,
      strokes: m.strokes,
      features: m.features,
      updated: m.updated,
      current: m.id === this.current,
    }));
  }
}

function fromBase64Url(text: string): Uint8Array {
  if (!/^[A-Za-z0-9_-]*$/.test(text)) throw new Error("the link contains characters that do not belong in it");
  const bin = atob(text.replace(/-/g, "+").replace(/_/g, "/"));
  return Uint8Array.from(bin, (c) => c.charCodeAt(0));
}

/** Whether an address fragment is a share link (either form). */
export function isLink(fragment: string): boolean {
  return fragment.startsWith("#s=") || fragment.startsWith("#z=");
}

/** Streams `bytes` through a (de)compression stream, refusing more than `limit` bytes out. */
export async function pipe(bytes: Uint8Array, stream: CompressionStream | DecompressionStream, limit: number): Promise<Uint8Array> {
  const reader = new Blob([bytes as BlobPart]).stream().pipeThrough(stream).getReader();
  const parts: Uint8Array[] = [];
  let total = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    total += value.length;
    if (total > limit) throw new Error("the link's session is too large");
    parts.push(value);
  }
  const out = new Uint8Array(total);
  let o = 0;
  for (const p of parts) {
    out.set(p, o);
    o += p.length;
  }
  return out;
}

/**
 * The session JSON in a link's fragment: `#z=...` (the short form, read and checked in Rust) or
 * `#s=...` (base64url of the raw-deflated JSON).
 */
export async function decodeLink(fragment: string): Promise<string> {
  if (fragment.startsWith("#z=")) {
    try {
      return short_link_session(fragment.slice(1));
    } catch (e) {
      throw new Error(errorText(e));
    }
  }
  const m = /^#s=(.*)$/s.exec(fragment);
  if (!m) throw new Error("it does not hold a design");
  let bytes: Uint8Array;
  try {
    bytes = await pipe(fromBase64Url(m[1]), new DecompressionStream("deflate-raw"), 16 << 20);
  } catch (e) {
    const msg = errorText(e);
    throw new Error(msg.includes("too large") || msg.includes("belong") ? msg : "it is cut short or damaged (the part after #s= does not unpack)");
  }
  try {
    return new TextDecoder("utf-8", { fatal: true }).decode(bytes);
  } catch {
    throw new Error("its design is not text (the link is damaged)");
  }
}
