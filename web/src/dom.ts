// Small DOM helpers the shell's modules share: element lookup by id, pointer capture, modifier
// bits, error text, list buttons and file downloads. Nothing here keeps state.

export const $ = <T extends HTMLElement>(id: string): T => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`missing #${id}`);
  return el as T;
};

/** Captures a pointer for an element; one the browser does not consider active (synthetic events)
 * cannot be captured, and drawing works without the capture. */
export function capturePointer(el: HTMLElement, id: number): void {
  try {
    el.setPointerCapture(id);
  } catch {
    // Not capturable: events still arrive while the pointer is over the element.
  }
}

/** The modifier keys as the handle takes them: Shift 1, Ctrl/Cmd 2, Alt 4. */
export function modifiers(e: PointerEvent | MouseEvent): number {
  return (e.shiftKey ? 1 : 0) | (e.ctrlKey || e.metaKey ? 2 : 0) | (e.altKey ? 4 : 0);
}

export function errorMessage(e: unknown): string {
  if (e instanceof Error) return e.message;
  return String(e);
}

/** A small button for a row of the stroke or feature list. */
export function listButton(text: string, title: string, testid: string, onClick: () => void): HTMLButtonElement {
  const b = document.createElement("button");
  b.textContent = text;
  b.title = title;
  b.dataset.testid = testid;
  b.addEventListener("click", onClick);
  return b;
}

/** A switch for a row of a list: `onChange` gets its new state. */
export function listCheckbox(checked: boolean, title: string, testid: string, onChange: (checked: boolean) => void): HTMLInputElement {
  const c = document.createElement("input");
  c.type = "checkbox";
  c.checked = checked;
  c.title = title;
  c.dataset.testid = testid;
  c.addEventListener("change", () => onChange(c.checked));
  return c;
}

/** Offers `bytes` as a file download named `name`. */
export function download(bytes: Uint8Array, name: string, mime: string): void {
  const blob = new Blob([bytes as BlobPart], { type: mime });
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
