// A game server's TypeScript client against the types openapi-typescript generated from the
// gateway's /openapi.json (schema.d.ts, beside this file when tests/clients/test_openapi_clients.py
// type-checks it with tsc --strict). It compiles only if the document types what it uses.
import type { components, operations, paths } from "./schema";

type Schemas = components["schemas"];
type GenerateRequest = Schemas["GenerateRequest"];
type GenerateResult = operations["generate"]["responses"][200]["content"]["application/json"];
type ErrorEnvelope = operations["generate"]["responses"][422]["content"]["application/json"];
type JobCreated = paths["/v1/jobs"]["post"]["responses"][202]["content"]["application/json"];
type JobResult = operations["get_job_result"]["responses"][200]["content"]["application/json"];
type StreamMessage = Schemas["StreamMessage"];

export class GatewayError extends Error {
  constructor(public readonly status: number, public readonly body: ErrorEnvelope) {
    super(`${body.error.type} (${body.error.field ?? "request"}): ${body.error.message}`);
  }
}

async function call<T>(base: string, path: string, init?: RequestInit): Promise<T> {
  const r = await fetch(base + path, { ...init, headers: { "Content-Type": "application/json" } });
  if (!r.ok) throw new GatewayError(r.status, (await r.json()) as ErrorEnvelope);
  return (await r.json()) as T;
}

export async function generateJson(base: string, story: string): Promise<GenerateResult> {
  const body: GenerateRequest = { story, scene_name: "park", format: "json", seed: 7 };
  return call<GenerateResult>(base, "/v1/generate", { method: "POST", body: JSON.stringify(body) });
}

export async function submitJob(base: string, story: string): Promise<string> {
  const created = await call<JobCreated>(base, "/v1/jobs", {
    method: "POST",
    body: JSON.stringify({ request: { story, scene_name: "park", format: "json" } }),
  });
  return created.jobs[0].id;
}

export async function jobResult(base: string, id: string): Promise<JobResult> {
  const job = await call<Schemas["JobPublic"]>(base, `/v1/jobs/${id}`);
  if (job.status !== "complete") throw new Error(`job ${id} is ${job.status}: ${job.error?.message ?? ""}`);
  return call<JobResult>(base, job.result_url ?? `/v1/jobs/${id}/result`);
}

// The hip's path of a result: one [x, y, z] per frame, metres, Y up.
export function rootPath(result: GenerateResult): number[][] {
  return result.frames.map((f: Schemas["Frame"]) => f.root);
}

// One NDJSON line (or WebSocket text) of a stream, narrowed on its `type`.
export function onStreamLine(line: string, joints: string[]): string[] {
  const m = JSON.parse(line) as StreamMessage;
  switch (m.type) {
    case "plan":
      return m.skeleton.joint_names;
    case "pick":
      return [m.pick.caption];
    case "frames":
      return m.frames.map((f) => `${f.frame}: ${joints[0]} at ${f.root.join(",")}`);
    case "done":
      return m.sources.map((s) => s.name);
    case "error":
      return [m.error.field ?? "", m.error.message];
    case "cast": // a story with several characters: their names, then each message names its `character`
      return m.characters;
  }
}
