// Mistakes a client could make; each line marked `// error:` must fail tsc against the generated
// types (tests/clients/test_openapi_clients.py), proving the check reads the document.
import type { components, operations } from "./schema";

type Schemas = components["schemas"];
type GenerateResult = operations["generate"]["responses"][200]["content"]["application/json"];

export const noKind: Schemas["GenerateRequest"] = { scene_name: "park", plan: { segments: [{ target: [1, 2] }] } }; // error: a plan segment needs its kind
export const badFormat: Schemas["GenerateRequest"] = { story: "Hi.", format: "mp4" }; // error: not a format
export const seedAsText: Schemas["JobSpec"] = { story: "Hi.", seed: "7" }; // error: seed is a number

export function misspelt(result: GenerateResult): number {
  return result.framez.length; // error: no such field
}

export function wrongKind(m: Schemas["StreamMessage"]): number {
  if (m.type === "plan") return m.frames.length; // error: a plan has no frames
  return 0;
}

export const lostField: string = ({} as Schemas["ErrorEnvelope"]).error.field; // error: field may be null
