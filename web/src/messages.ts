// The error banner (over the view, out of the page flow, so the canvas never moves under a
// stroke) and the progress indicator for slow synchronous work.

import type { Banner } from "./app.js";
import { $ } from "./dom.js";

/** The longest message the banner shows (longer ones, e.g. echoing a file's text, are cut). */
const MAX_MESSAGE = 300;

export function showError(banner: Banner, message: string, fromStroke = false): void {
  if (message.length > MAX_MESSAGE) message = `${message.slice(0, MAX_MESSAGE - 1)}…`;
  banner.last = message;
  banner.fromStroke = fromStroke;
  banner.fromEditor = false;
  $("error-text").textContent = message;
  $("error-banner").hidden = false;
}

/**
 * Shows the handle's message (`message`, "" for none) after a change: a message is shown; with
 * none, a banner that showed an earlier one goes (the handle clears its message when an edit
 * succeeds, so what the banner said is no longer so). Other banners (a file, a link) stay.
 */
export function showEditorMessage(banner: Banner, message: string, fromStroke = false): void {
  if (message) {
    showError(banner, message, fromStroke);
    banner.fromEditor = true;
  } else if (banner.fromEditor) {
    clearError(banner);
  }
}

export function clearError(banner: Banner): void {
  banner.fromStroke = false;
  banner.fromEditor = false;
  $("error-banner").hidden = true;
}

/** Waits until the browser has painted (e.g. the progress indicator, before synchronous work). */
export function painted(): Promise<void> {
  return new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));
}

/**
 * Runs work done elsewhere (a worker) with the progress indicator, starting it at once: the page
 * is free meanwhile, so waiting for a paint first would only delay it (a frame of a slow
 * rasterizer can take a good part of a second).
 */
export async function whileWorking<T>(label: string, work: () => Promise<T>): Promise<T> {
  const p = $("progress");
  $("progress-text").textContent = label;
  p.hidden = false;
  try {
    return await work();
  } finally {
    p.hidden = true;
  }
}

/** Runs `work` with the progress indicator (it only becomes visible after ~200 ms). */
export async function withProgress<T>(label: string, work: () => T | Promise<T>): Promise<T> {
  const p = $("progress");
  $("progress-text").textContent = label;
  p.hidden = false;
  // Let the browser paint the indicator before the (synchronous) work blocks the thread.
  await painted();
  try {
    return await work();
  } finally {
    p.hidden = true;
  }
}
