/// <reference types="vitest/config" />
import react from "@vitejs/plugin-react";
import { defineConfig } from "vite";

// The service (worksite serve) answers /api; `npm run dev` proxies there so the page and API share an origin.
const apiTarget = process.env.WORKSITE_API_URL ?? "http://127.0.0.1:8000";

export default defineConfig({
  plugins: [react()],
  build: {
    outDir: "dist",
    sourcemap: false,
    // ECharts is split into its own chunks, loaded only by the routes that draw plots.
    chunkSizeWarningLimit: 1200,
  },
  server: { proxy: { "/api": apiTarget } },
  test: {
    include: ["src/**/*.test.ts"],
    environment: "node",
  },
});
