// Offline checks of rendered Kubernetes manifests (the output of `kubectl kustomize`):
//
//  1. schema: every object is built with its kubernetes-models class and validated (types,
//     required fields, enums, formats);
//  2. unknown fields: every key must be a field of its type in the Kubernetes API, walked
//     with the generated models of @kubernetes/client-node (kubernetes-models' validators
//     accept unknown keys, the API server with strict field validation does not);
//  3. with --policy: what deploy/k8s promises (non-root, read-only root filesystem, no
//     capabilities, gRPC probes, a headless Service selecting the pods, the flags from the
//     ConfigMap, a grace period covering the server's drain, memory covering the budgets).
//
// Usage: node validate-k8s.mjs --modules NODE_MODULES_DIR [--policy] RENDERED.yaml
// Exit 0 when everything passes, 1 with one line per problem otherwise.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
import { pathToFileURL } from "node:url";

const args = process.argv.slice(2);
let modules = null;
let policy = false;
const files = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === "--modules") modules = args[++i];
  else if (args[i] === "--policy") policy = true;
  else files.push(args[i]);
}
if (!modules || files.length !== 1) {
  console.error("usage: validate-k8s.mjs --modules NODE_MODULES_DIR [--policy] RENDERED.yaml");
  process.exit(2);
}
const require = createRequire(path.join(path.resolve(modules), "noop.js"));
const yaml = require("js-yaml");
const clientModels = await import(
  pathToFileURL(path.join(path.resolve(modules), "@kubernetes/client-node/dist/gen/models/ObjectSerializer.js")).href
);

const problems = [];
const docs = yaml.loadAll(fs.readFileSync(files[0], "utf8")).filter((d) => d !== null);
if (docs.length === 0) problems.push(`${files[0]}: no objects`);

// ------------------------------------------------------------------ 1. and 2. per object
function modelsClass(apiVersion, kind) {
  const [group, version] = apiVersion.includes("/") ? apiVersion.split("/") : [null, apiVersion];
  let mod;
  try {
    mod = require(group ? `kubernetes-models/${group}/${version}` : `kubernetes-models/${version}`);
  } catch {
    return null;
  }
  return mod[kind] ?? null;
}

function clientType(apiVersion, kind) {
  const version = apiVersion.split("/").pop();
  return `${version[0].toUpperCase()}${version.slice(1)}${kind}`;
}

// Walks value as the client model type `type`; reports keys the type does not have.
function unknownFields(value, type, where) {
  if (value === null || value === undefined) return;
  let m;
  if ((m = /^Array<(.+)>$/.exec(type))) {
    if (Array.isArray(value)) value.forEach((v, i) => unknownFields(v, m[1], `${where}[${i}]`));
    return;
  }
  if ((m = /^\{ \[key: string\]: (.+); \}$/.exec(type))) {
    if (typeof value === "object" && !Array.isArray(value)) {
      for (const [k, v] of Object.entries(value)) unknownFields(v, m[1], `${where}.${k}`);
    }
    return;
  }
  const cls = clientModels[type];
  if (!cls || typeof cls.getAttributeTypeMap !== "function") return; // a primitive, IntOrString, any
  if (typeof value !== "object" || Array.isArray(value)) return; // a type error: the schema's job
  const fields = new Map(cls.getAttributeTypeMap().map((a) => [a.baseName, a.type]));
  for (const [k, v] of Object.entries(value)) {
    if (!fields.has(k)) problems.push(`${where}.${k}: unknown field (not in ${type})`);
    else unknownFields(v, fields.get(k), `${where}.${k}`);
  }
}

for (const doc of docs) {
  const id = `${doc.kind ?? "?"}/${doc.metadata?.name ?? "?"}`;
  if (typeof doc.apiVersion !== "string" || typeof doc.kind !== "string") {
    problems.push(`${id}: no apiVersion or kind`);
    continue;
  }
  const Model = modelsClass(doc.apiVersion, doc.kind);
  if (!Model) {
    problems.push(`${id}: no schema for ${doc.apiVersion} ${doc.kind}`);
    continue;
  }
  try {
    new Model(doc).validate();
  } catch (e) {
    problems.push(`${id}: ${String(e.message).replace(/\s+/g, " ")}`);
  }
  const type = clientType(doc.apiVersion, doc.kind);
  if (!clientModels[type]) problems.push(`${id}: no field list for ${type}`);
  else unknownFields(doc, type, id);
}

// ------------------------------------------------------------------ 3. the promises
function quantityBytes(q) {
  const m = /^([0-9.]+)([KMGT]i?)?$/.exec(String(q));
  if (!m) return NaN;
  const unit = { K: 1e3, M: 1e6, G: 1e9, T: 1e12, Ki: 2 ** 10, Mi: 2 ** 20, Gi: 2 ** 30, Ti: 2 ** 40 };
  return Number(m[1]) * (m[2] ? unit[m[2]] : 1);
}
function quantityCores(q) {
  const s = String(q);
  return s.endsWith("m") ? Number(s.slice(0, -1)) / 1000 : Number(s);
}
const subset = (sel, labels) => Object.entries(sel ?? {}).every(([k, v]) => labels?.[k] === v) &&
  Object.keys(sel ?? {}).length > 0;

function checkPolicy() {
  const need = (cond, msg) => { if (!cond) problems.push(`policy: ${msg}`); };
  const byKind = (kind) => docs.filter((d) => d.kind === kind);
  const one = (kind) => {
    const all = byKind(kind);
    need(all.length === 1, `expected one ${kind}, found ${all.length}`);
    return all[0];
  };
  const dep = one("Deployment"), svc = one("Service"), hpa = one("HorizontalPodAutoscaler");
  const pdb = one("PodDisruptionBudget"), cm = one("ConfigMap");
  if (!dep || !svc || !hpa || !pdb || !cm) return;

  const pod = dep.spec.template.spec;
  const podLabels = dep.spec.template.metadata?.labels;
  const c = pod.containers.find((x) => x.name === "hexmesh-server");
  need(c, "Deployment has no container hexmesh-server");
  if (!c) return;
  need(subset(dep.spec.selector.matchLabels, podLabels), "Deployment selector does not match its pods");
  need(Number.isInteger(dep.spec.replicas) && dep.spec.replicas >= 1, "Deployment replicas not set");

  // Security.
  const sc = c.securityContext ?? {};
  need((sc.runAsNonRoot ?? pod.securityContext?.runAsNonRoot) === true, "runAsNonRoot is not true");
  need((sc.runAsUser ?? pod.securityContext?.runAsUser) !== 0, "runs as uid 0");
  need(sc.readOnlyRootFilesystem === true, "readOnlyRootFilesystem is not true");
  need(sc.allowPrivilegeEscalation === false, "allowPrivilegeEscalation is not false");
  need((sc.capabilities?.drop ?? []).includes("ALL"), "capabilities do not drop ALL");
  need(sc.privileged !== true, "privileged");
  need(pod.automountServiceAccountToken === false, "service account token mounted");

  const grpcPort = (c.ports ?? []).find((p) => p.name === "grpc")?.containerPort;
  need(grpcPort, "no container port named grpc");

  // Flags: every $(VAR) in args comes from the ConfigMap the pods load.
  const cmVars = cm.data ?? {};
  const fromCm = (c.envFrom ?? []).some((e) => e.configMapRef?.name === cm.metadata.name);
  need(fromCm, `the container does not load ConfigMap ${cm.metadata.name}`);
  const args = c.args ?? [];
  for (const a of args) {
    for (const [, v] of String(a).matchAll(/\$\(([A-Z0-9_]+)\)/g)) {
      need(v in cmVars, `args use $(${v}), which ConfigMap ${cm.metadata.name} does not define`);
    }
  }
  const flag = (name) => {
    const i = args.indexOf(name);
    if (i < 0) return undefined;
    const v = String(args[i + 1]);
    const m = /^\$\(([A-Z0-9_]+)\)$/.exec(v);
    return m ? cmVars[m[1]] : v;
  };
  need(String(flag("--listen") ?? "").endsWith(`:${grpcPort}`), `--listen is not on port ${grpcPort}`);

  // Probes: native gRPC health, on the gRPC port or on the plaintext --health-listen port
  // (named "health"). The kubelet's gRPC probes speak plaintext only, so with TLS on the
  // gRPC port they must use the health port.
  const healthPort = (c.ports ?? []).find((p) => p.name === "health")?.containerPort;
  const healthListen = flag("--health-listen");
  if (healthListen !== undefined) {
    need(healthPort && String(healthListen).endsWith(`:${healthPort}`),
      `--health-listen ${healthListen} is not on the container port named health`);
  }
  const probePorts = [grpcPort, ...(healthListen !== undefined && healthPort ? [healthPort] : [])];
  const tls = args.includes("--tls-cert");
  for (const probe of ["livenessProbe", "readinessProbe"]) {
    const port = c[probe]?.grpc?.port;
    need(probePorts.includes(port), `${probe} is not a gRPC probe on port ${probePorts.join(" or ")}`);
    need(!(tls && port === grpcPort),
      `${probe} is a plaintext gRPC probe on the TLS port ${grpcPort}: use the --health-listen port`);
  }

  // Files the flags read lie in a mounted volume, and a Secret they read is not optional
  // (a pod without it would exit 2 at once).
  for (const f of ["--tls-cert", "--tls-key", "--tls-client-ca", "--auth-token-file"]) {
    const file = flag(f);
    if (file === undefined) continue;
    const m = (c.volumeMounts ?? []).find((vm) => String(file).startsWith(vm.mountPath.replace(/\/?$/, "/")));
    need(m, `${f} ${file} is in no mounted volume`);
    const vol = m && (pod.volumes ?? []).find((v) => v.name === m.name);
    if (vol?.secret) need(vol.secret.optional !== true, `${f} reads Secret volume ${vol.name}, which is optional`);
  }

  // Drain: terminationGracePeriodSeconds covers the preStop pause and the server's grace.
  const grace = Number(flag("--grace-seconds") ?? 30);
  const pause = Number(c.lifecycle?.preStop?.sleep?.seconds ?? 0);
  const tgp = pod.terminationGracePeriodSeconds ?? 30;
  need(tgp >= grace + pause + 5,
    `terminationGracePeriodSeconds ${tgp} < --grace-seconds ${grace} + preStop ${pause} + 5`);

  // Resources match the budgets: one core per worker, ~150 bytes per hex at the peak.
  const workers = Number(flag("--max-concurrent"));
  const hexes = Number(flag("--max-elements"));
  const reqBytes = Number(flag("--max-request-bytes") ?? 64 * 2 ** 20);
  const queued = Number(flag("--max-queued") ?? workers);
  need(workers >= 1 && hexes >= 1, "--max-concurrent and --max-elements must be set (>= 1)");
  const res = c.resources ?? {};
  const memLimit = quantityBytes(res.limits?.memory);
  const memRequest = quantityBytes(res.requests?.memory);
  const needed = workers * hexes * 150 + (workers + queued) * reqBytes + 128 * 2 ** 20;
  need(memLimit >= needed,
    `memory limit ${res.limits?.memory} < ${(needed / 2 ** 20).toFixed(0)}Mi that ` +
    `${workers} workers x ${hexes} hexes x 150 B + requests + 128Mi need`);
  need(memRequest <= memLimit, "memory request above the limit");
  need(quantityCores(res.requests?.cpu) >= workers, `cpu request below one core per worker (${workers})`);

  // Service: headless, selects the pods, ports by name.
  need(svc.spec.clusterIP === "None", "Service is not headless (clusterIP: None)");
  need(subset(svc.spec.selector, podLabels), "Service selector does not match the pods");
  for (const p of svc.spec.ports ?? []) {
    need((c.ports ?? []).some((cp) => cp.name === p.targetPort || cp.containerPort === p.targetPort),
      `Service port ${p.name} targets ${p.targetPort}, which the container does not have`);
  }

  // HPA on CPU for this Deployment; PDB over the same pods.
  need(hpa.spec.scaleTargetRef.kind === "Deployment" && hpa.spec.scaleTargetRef.name === dep.metadata.name,
    "HPA does not scale the Deployment");
  need((hpa.spec.metrics ?? []).some((m) => m.resource?.name === "cpu"), "HPA has no CPU metric");
  need((hpa.spec.minReplicas ?? 1) <= hpa.spec.maxReplicas, "HPA minReplicas > maxReplicas");
  need((hpa.spec.minReplicas ?? 1) >= 2, "HPA minReplicas < 2: the PDB would block every drain");
  need(subset(pdb.spec.selector?.matchLabels, podLabels), "PDB selector does not match the pods");

  // Secrets mounted (TLS material and the token).
  const secretVolumes = (pod.volumes ?? []).filter((v) => v.secret).map((v) => v.name);
  for (const v of ["tls", "auth"]) {
    need(secretVolumes.includes(v), `no Secret volume ${v}`);
    need((c.volumeMounts ?? []).some((m) => m.name === v && m.readOnly === true), `volume ${v} not mounted read-only`);
  }
}
if (policy) checkPolicy();

if (problems.length) {
  for (const p of problems) console.log(`validate-k8s: ${p}`);
  console.log(`validate-k8s: ${files[0]}: ${problems.length} problem(s) in ${docs.length} objects`);
  process.exit(1);
}
console.log(`validate-k8s: ${files[0]}: ${docs.length} objects valid` +
  ` (${docs.map((d) => d.kind).join(", ")})${policy ? ", policy checks passed" : ""}`);
