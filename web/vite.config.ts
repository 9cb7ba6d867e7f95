import { copyFileSync, mkdirSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { defineConfig, type Plugin } from "vite";

const outDir = fileURLToPath(new URL("../src/robi/interfaces/web/static", import.meta.url));

// The API's interactive docs (/docs) use Swagger UI; its two files are served from here, so
// the page works offline (FastAPI's default loads them from a CDN).
function swaggerUiOffline(): Plugin {
  return {
    name: "swagger-ui-offline",
    closeBundle() {
      const from = fileURLToPath(new URL("./node_modules/swagger-ui-dist/", import.meta.url));
      mkdirSync(`${outDir}/swagger`, { recursive: true });
      for (const name of ["swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png"]) {
        copyFileSync(from + name, `${outDir}/swagger/${name}`);
      }
    },
  };
}

// The build lands in the Python package, which serves it (robi serve).
export default defineConfig({
  base: "./",
  build: {
    outDir,
    emptyOutDir: true,
    chunkSizeWarningLimit: 6000,
  },
  plugins: [swaggerUiOffline()],
  server: { proxy: { "/api": "http://127.0.0.1:8000" } },
});
