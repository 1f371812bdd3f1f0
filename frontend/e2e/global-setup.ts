// Start the real service for the specs: `worksite serve --demo` on a free loopback port, SQLite in a temporary
// folder, and a fleet key for the demo site. The keys and URL reach the specs through process.env.
import { type ChildProcess, execFileSync, spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const REPO = resolve(import.meta.dirname, "..", "..");
const WORKSITE = process.env.WORKSITE_BIN ?? join(REPO, ".venv", "bin", "worksite");

function freePort(): Promise<number> {
  return new Promise((done, fail) => {
    const server = createServer();
    server.listen(0, "127.0.0.1", () => {
      const address = server.address();
      server.close(() => (typeof address === "object" && address ? done(address.port) : fail(new Error("no port"))));
    });
  });
}

async function waitForHealth(url: string, service: ChildProcess, log: () => string): Promise<void> {
  const deadline = Date.now() + 90_000;
  while (Date.now() < deadline) {
    if (service.exitCode !== null) throw new Error(`the service exited (${service.exitCode}):\n${log()}`);
    try {
      if ((await fetch(`${url}/api/v1/health`)).ok) return;
    } catch {
      // not listening yet
    }
    await new Promise((wait) => setTimeout(wait, 250));
  }
  throw new Error(`the service did not answer at ${url} within 90 s:\n${log()}`);
}

export default async function globalSetup(): Promise<() => Promise<void>> {
  const dataDir = mkdtempSync(join(tmpdir(), "worksite-e2e-"));
  const port = await freePort();
  const url = `http://127.0.0.1:${port}`;
  const env = { ...process.env, WORKSITE_DATA_DIR: dataDir, WORKSITE_WORKERS: "2" };
  let output = "";
  const service = spawn(WORKSITE, ["serve", "--demo", "--host", "127.0.0.1", "--port", String(port)], {
    env,
    stdio: ["ignore", "pipe", "pipe"],
  });
  service.stdout?.on("data", (chunk: Buffer) => (output += chunk.toString()));
  service.stderr?.on("data", (chunk: Buffer) => (output += chunk.toString()));
  await waitForHealth(url, service, () => output);
  const admin = /admin API key [^:]*: (wsp_\S+)/.exec(output)?.[1];
  if (!admin) throw new Error(`the service printed no admin key:\n${output}`);
  const fleet = execFileSync(WORKSITE, ["keys", "create", "--role", "fleet", "--site", "1", "--label", "e2e fleet"], { env })
    .toString()
    .trim()
    .split("\n")
    .at(-1);
  process.env.E2E_BASE_URL = url;
  // The service's data folder: a spec that runs `worksite gateway` points it at the same database.
  process.env.E2E_DATA_DIR = dataDir;
  process.env.E2E_ADMIN_KEY = admin;
  process.env.E2E_FLEET_KEY = fleet;
  return async () => {
    service.kill("SIGTERM");
    await new Promise((done) => {
      const timer = setTimeout(() => {
        service.kill("SIGKILL");
        done(null);
      }, 10_000);
      service.on("exit", () => {
        clearTimeout(timer);
        done(null);
      });
    });
    rmSync(dataDir, { recursive: true, force: true });
  };
}
