// The design store: every design (on the built-in model or on a mesh of the designer's) has its
// own slot in IndexedDB, listed in the Recent menu. A slot is written by write-then-verify-then-
// swap: the new content must parse again (checked in Rust), is written beside the slot, read back
// and compared, and only then replaces the slot in one transaction. A save that fails any step
// leaves the previous content in place. The meshes designs were made on are kept too (by content
// hash), so a recent design or a share link on a mesh this browser has seen opens without a file.

export interface MeshRef {
  name: string;
  hash: string;
  builtin: boolean;
}

/** What the Recent menu lists of a design (the slot's content is kept apart). */
export interface DesignMeta {
  id: string;
  name: string;
  mesh: MeshRef;
  strokes: number;
  features: number;
  /** When the design was last edited (ms since 1970); opening or viewing does not change it. */
  updated: number;
  created: number;
  /** A small picture of the design (a data: URL), once one was drawn. */
  thumb: string | null;
  /** The share link (its fragment's hash) the design was opened from or last shared as. */
  origin: string | null;
}

interface DesignBody {
  id: string;
  session: string;
  history: string;
}

interface StoredMesh {
  hash: string;
  name: string;
  /** The file (a Blob; meshes kept by earlier versions hold the bytes). */
  bytes: Blob | Uint8Array;
}

const DB_NAME = "streamform";
const DB_VERSION = 1;
/** Meshes larger than this are not kept (the designer opens the file again). */
const MAX_KEPT_MESH_BYTES = 256 << 20;

function request<T>(r: IDBRequest<T>): Promise<T> {
  return new Promise((resolve, reject) => {
    r.onsuccess = () => resolve(r.result);
    r.onerror = () => reject(r.error ?? new Error("storage request failed"));
  });
}

function done(tx: IDBTransaction): Promise<void> {
  return new Promise((resolve, reject) => {
    tx.oncomplete = () => resolve();
    tx.onerror = () => reject(tx.error ?? new Error("storage transaction failed"));
    tx.onabort = () => reject(tx.error ?? new Error("storage transaction aborted"));
  });
}

/** A short text hash (FNV-1a, 52 bits) naming a share link's fragment. */
export function textHash(text: string): string {
  let h1 = 0x811c9dc5;
  let h2 = 0x01000193;
  for (let i = 0; i < text.length; i++) {
    const c = text.charCodeAt(i);
    h1 = Math.imul(h1 ^ c, 0x01000193) >>> 0;
    h2 = Math.imul(h2 ^ c, 0x5bd1e995) >>> 0;
  }
  return `${h1.toString(16).padStart(8, "0")}${(h2 & 0xfffff).toString(16).padStart(5, "0")}`;
}

export function newId(): string {
  const r = new Uint32Array(2);
  crypto.getRandomValues(r);
  return `d${Date.now().toString(36)}${r[0].toString(36)}${r[1].toString(36)}`;
}

/**
 * The store. Without IndexedDB (a private window that refuses it, storage off) it keeps designs in
 * memory for this visit only and `persistent` is false.
 */
export class DesignStore {
  private db: IDBDatabase | null = null;
  private metas = new Map<string, DesignMeta>();
  private memory = new Map<string, DesignBody>();
  private memoryMeshes = new Map<string, StoredMesh>();
  private last: string | null = null;
  /** Saves in order, one at a time. */
  private chain: Promise<unknown> = Promise.resolve();
  persistent = false;

  /** Opens the database and reads the list of designs. Never throws. */
  async open(): Promise<string | null> {
    try {
      const r = indexedDB.open(DB_NAME, DB_VERSION);
      r.onupgradeneeded = () => {
        const db = r.result;
        for (const name of ["meta", "body"]) if (!db.objectStoreNames.contains(name)) db.createObjectStore(name, { keyPath: "id" });
        if (!db.objectStoreNames.contains("meshes")) db.createObjectStore("meshes", { keyPath: "hash" });
        if (!db.objectStoreNames.contains("kv")) db.createObjectStore("kv");
      };
      this.db = await request(r);
      const tx = this.db.transaction(["meta", "kv"], "readonly");
      const metas = (await request(tx.objectStore("meta").getAll())) as DesignMeta[];
      for (const m of metas) if (m && typeof m.id === "string") this.metas.set(m.id, m);
      const last = await request(tx.objectStore("kv").get("lastEdited"));
      this.last = typeof last === "string" ? last : null;
      this.persistent = true;
      return null;
    } catch (e) {
      this.db = null;
      return e instanceof Error ? e.message : String(e);
    }
  }

  /** The designs, most recently edited first. */
  list(): DesignMeta[] {
    return [...this.metas.values()].sort((a, b) => b.updated - a.updated || b.created - a.created);
  }

  get(id: string): DesignMeta | undefined {
    return this.metas.get(id);
  }

  /** The design edited last (or, when none was edited, the newest). */
  lastEdited(): DesignMeta | undefined {
    return (this.last ? this.metas.get(this.last) : undefined) ?? this.list()[0];
  }

  byOrigin(origin: string): DesignMeta | undefined {
    return this.list().find((m) => m.origin === origin);
  }

  async body(id: string): Promise<DesignBody | undefined> {
    if (!this.db) return this.memory.get(id);
    const tx = this.db.transaction("body", "readonly");
    const b = (await request(tx.objectStore("body").get(id))) as DesignBody | undefined;
    return b && typeof b.session === "string" && typeof b.history === "string" ? b : undefined;
  }

  /**
   * Writes a design's slot: `check` must accept the content first (it throws otherwise); the
   * content is written beside the slot, read back and compared, and then swapped in with its
   * listing. `edited` marks it as the design edited last. Saves run one after another.
   */
  save(meta: DesignMeta, body: { session: string; history: string }, edited: boolean, check: (s: string, h: string) => void): Promise<void> {
    const run = async () => {
      check(body.session, body.history);
      const full: DesignBody = { id: meta.id, ...body };
      if (!this.db) {
        this.memory.set(meta.id, full);
      } else {
        const staging: DesignBody = { ...full, id: `${meta.id}~next` };
        let tx = this.db.transaction("body", "readwrite");
        tx.objectStore("body").put(staging);
        await done(tx);
        tx = this.db.transaction("body", "readonly");
        const back = (await request(tx.objectStore("body").get(staging.id))) as DesignBody | undefined;
        if (!back || back.session !== full.session || back.history !== full.history) {
          throw new Error("the saved design did not read back the same");
        }
        tx = this.db.transaction(["body", "meta", "kv"], "readwrite");
        tx.objectStore("body").put(full);
        tx.objectStore("body").delete(staging.id);
        tx.objectStore("meta").put(meta);
        if (edited) tx.objectStore("kv").put(meta.id, "lastEdited");
        await done(tx);
      }
      this.metas.set(meta.id, meta);
      if (edited) this.last = meta.id;
    };
    const next = this.chain.then(run, run);
    this.chain = next.catch(() => undefined);
    return next;
  }

  /** Updates a design's listing only (its picture, its share link). */
  async updateMeta(id: string, change: Partial<DesignMeta>): Promise<void> {
    const m = this.metas.get(id);
    if (!m) return;
    const meta = { ...m, ...change, id };
    this.metas.set(id, meta);
    if (!this.db) return;
    const run = async () => {
      const tx = this.db!.transaction("meta", "readwrite");
      tx.objectStore("meta").put(meta);
      await done(tx);
    };
    const next = this.chain.then(run, run);
    this.chain = next.catch(() => undefined);
    return next;
  }

  /** Deletes a design's slot. */
  async remove(id: string): Promise<void> {
    this.metas.delete(id);
    this.memory.delete(id);
    if (this.last === id) this.last = null;
    if (!this.db) return;
    const tx = this.db.transaction(["body", "meta"], "readwrite");
    tx.objectStore("body").delete(id);
    tx.objectStore("meta").delete(id);
    await done(tx);
  }

  /** Keeps a mesh file's bytes under its content hash (quietly skipped when too big or full). */
  async keepMesh(hash: string, name: string, bytes: Blob): Promise<void> {
    if (bytes.size > MAX_KEPT_MESH_BYTES) return;
    const m: StoredMesh = { hash, name, bytes };
    if (!this.db) {
      this.memoryMeshes.set(hash, m);
      return;
    }
    try {
      const tx = this.db.transaction("meshes", "readwrite");
      tx.objectStore("meshes").put(m);
      await done(tx);
    } catch {
      // Not kept: opening the design later asks for the file.
    }
  }

  async mesh(hash: string): Promise<StoredMesh | undefined> {
    if (!this.db) return this.memoryMeshes.get(hash);
    try {
      const tx = this.db.transaction("meshes", "readonly");
      const m = (await request(tx.objectStore("meshes").get(hash))) as StoredMesh | undefined;
      return m && (m.bytes instanceof Blob || m.bytes instanceof Uint8Array) ? m : undefined;
    } catch {
      return undefined;
    }
  }

  /** Waits for the saves started so far. */
  settled(): Promise<unknown> {
    return this.chain;
  }
}
