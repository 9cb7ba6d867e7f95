import { defineConfig } from "vite";

// The build lands in the Python package, which serves it (robi serve).
export default defineConfig({
  base: "./",
  build: {
    outDir: "../src/robi/interfaces/web/static",
    emptyOutDir: true,
    chunkSizeWarningLimit: 6000,
  },
  server: { proxy: { "/api": "http://127.0.0.1:8000" } },
});
