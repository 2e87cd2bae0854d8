// The reader worker: reads one mesh file off the page's thread (the import and the mesh check
// are most of an open's time on a large mesh). The page posts `{ name, file }` (a Blob, not
// copied) and gets `{ packed }` (the bytes `Handle.open_read` takes, transferred) or `{ error }`
// (the message an open on the page would give). A worker reads one file and is closed after, so
// the memory the read took goes with it.
import init, { read_mesh, read_mesh_steps, warm_reader } from "./pkg/streamform_web.js";

interface Scope {
  postMessage(message: unknown, transfer?: Transferable[]): void;
  onmessage: ((e: MessageEvent) => void) | null;
}
const scope = self as unknown as Scope;
const started = performance.now();
let initMs = 0;
// (A module that cannot load here leaves the read to the page: `{ unavailable }`.)
let unavailable: string | null = null;
const loaded = init().then(
  () => void (initMs = performance.now() - started),
  (err: unknown) => void (unavailable = String(err)),
);

// A reader started ahead of the next open (`{ warm: true }`) reads a small mesh a few times
// while no file has come, one read per task (a file that comes waits for one at most): the
// engine compiles code that has run a while for speed, so the file's read takes about half the
// time. It posts `{ warmed }` when done.
let reading = false;
function warmUp(left: number): void {
  if (reading || unavailable !== null) return;
  if (left === 0) {
    scope.postMessage({ warmed: true });
    return;
  }
  warm_reader(1);
  setTimeout(() => warmUp(left - 1), 0);
}

scope.onmessage = (e: MessageEvent) => {
  if ((e.data as { warm?: boolean }).warm) {
    void loaded.then(() => warmUp(5));
    return;
  }
  reading = true;
  const { name, file } = e.data as { name: string; file: Blob };
  void (async () => {
    try {
      // (The file is read while the module loads.)
      const t0 = performance.now();
      let bytes: Uint8Array;
      try {
        bytes = new Uint8Array(await file.arrayBuffer());
      } catch (err) {
        throw new Error(`could not read ${name}: ${err instanceof Error ? err.message : String(err)}`);
      }
      const fileMs = performance.now() - t0;
      await loaded;
      if (unavailable !== null) {
        scope.postMessage({ unavailable });
        return;
      }
      const t1 = performance.now();
      const packed = read_mesh(name, bytes);
      const steps =
        `start ${initMs.toFixed(0)}, file ${fileMs.toFixed(0)}, ` +
        `read ${(performance.now() - t1).toFixed(0)}: ${read_mesh_steps()}`;
      scope.postMessage({ packed: packed.buffer, steps }, [packed.buffer]);
    } catch (err) {
      // A trap (a bug) leaves the module unusable; the worker is closed after this message.
      const why = err instanceof WebAssembly.RuntimeError ? `could not open ${name}: reading it hit an internal error` : undefined;
      scope.postMessage({ error: why ?? (err instanceof Error ? err.message : String(err)) });
    }
  })();
};
