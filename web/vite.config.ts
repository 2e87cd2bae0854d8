import { defineConfig } from "vite";
import { fileURLToPath } from "node:url";

const here = (p: string) => fileURLToPath(new URL(p, import.meta.url));

// The static site root is www/ (index.html, style.css); the shell's sources live in web/src and are
// reached through the /@shell alias. The built site goes to target/site: plain static files.
export default defineConfig({
  root: here("../www"),
  base: "./",
  resolve: { alias: { "/@shell": here("./src") } },
  build: { outDir: here("../target/site"), emptyOutDir: true, target: "es2022", chunkSizeWarningLimit: 4096 },
  server: { fs: { allow: [here("..")] } },
  // The solve worker imports the wasm module's ES glue (import.meta.url finds the .wasm).
  worker: { format: "es" },
});
