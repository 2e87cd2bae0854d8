// The solve worker: the same wasm module as the page, running `SolveWorker` off the page's thread.
// The page posts a job's bytes (an ArrayBuffer) and gets the reply's bytes back; "ready" once the
// module is loaded; a string starting with "error:" when the worker cannot go on (the page then
// solves on its own thread).
import init, { SolveWorker } from "./pkg/streamform_web.js";

interface Scope {
  postMessage(message: unknown, transfer?: Transferable[]): void;
  onmessage: ((e: MessageEvent) => void) | null;
}
const scope = self as unknown as Scope;

let solver: SolveWorker | null = null;

// After a committed design, idle time prepares the live previews of the next stroke in short
// steps (a job that arrives meanwhile runs after the current step).
let warming = false;
function warmLater(): void {
  if (warming) return;
  warming = true;
  setTimeout(() => {
    warming = false;
    if (!solver) return;
    try {
      if (solver.warm()) warmLater();
    } catch (err) {
      solver = null;
      scope.postMessage(`error: ${String(err)}`);
    }
  }, 0);
}

scope.onmessage = (e: MessageEvent) => {
  if (!solver) return;
  if (!(e.data instanceof ArrayBuffer)) return;
  try {
    const reply = solver.run(new Uint8Array(e.data));
    scope.postMessage(reply.buffer, [reply.buffer]);
    warmLater();
  } catch (err) {
    // A trap in the wasm module leaves it unusable.
    solver = null;
    scope.postMessage(`error: ${String(err)}`);
  }
};

init().then(
  () => {
    solver = new SolveWorker();
    scope.postMessage("ready");
  },
  (err: unknown) => scope.postMessage(`error: ${String(err)}`),
);
