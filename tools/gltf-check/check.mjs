// Checks one glTF file with two real clients and prints what they saw as ONE JSON object on
// stdout (tests/common/gltf_check.rs reads it):
//
//   node tools/gltf-check/check.mjs FILE.glb|FILE.gltf [--times T1,T2,...] [--animation INDEX]
//                                   [--vertices]
//
// 1. The Khronos glTF-Validator (npm `gltf-validator`, the official validator compiled from
//    Dart): every issue it finds, with its severity (0 error, 1 warning, 2 info, 3 hint).
// 2. three.js (npm `three`): GLTFLoader loads the file, an AnimationMixer plays animation
//    INDEX (default 0) and, at each time T (seconds, default 0), we read every glTF node's
//    WORLD position and, with --vertices, the first skinned mesh primitive's vertices as
//    three.js skins them on the CPU (`SkinnedMesh.getVertexPosition`).
//
// Why two clients: the validator knows the rules of the format (weights that sum to 1, inverse
// bind matrices whose last row is 0 0 0 1, strictly increasing key times ...) but plays
// nothing; three.js plays the file as a real viewer would, and is lenient (it renormalises
// weights on load, for one), so it cannot catch a bad file by itself. Together: the file is
// legal, AND a viewer puts the joints and the skin where vkskin says they are.
//
// Exit status: 0 whenever a report was printed, even for a file full of errors (judging the
// report is the caller's business); 1 only when the harness itself failed (bad arguments, an
// unreadable file, a bug here), with one message on stderr.

import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

// stdout carries the report and nothing else. three.js talks through console.warn/console.log
// (unsupported features, renamed nodes ...): send every console method to stderr, before
// three.js is even imported (hence the dynamic imports below).
for (const m of ['log', 'info', 'debug', 'warn', 'error']) {
    console[m] = (...args) => process.stderr.write(args.map(String).join(' ') + '\n');
}

function fail(message) {
    process.stderr.write(`gltf-check: ${message}\n`);
    process.exit(1);
}

const USAGE =
    'usage: node check.mjs FILE.glb|FILE.gltf [--times T1,T2,...] [--animation INDEX] [--vertices]';

function parseArgs(argv) {
    const args = { file: null, times: [0], animation: 0, vertices: false };
    for (let i = 0; i < argv.length; i++) {
        const a = argv[i];
        const value = () => {
            if (i + 1 >= argv.length) fail(`${a} needs a value\n${USAGE}`);
            return argv[++i];
        };
        if (a === '--times') {
            const v = value();
            // Number('') is 0: an empty piece ("1,,2") must be an error, not a time.
            args.times = v === '' ? [] : v.split(',').map((s) => (s.trim() === '' ? NaN : Number(s)));
            if (args.times.some((t) => !Number.isFinite(t))) fail(`--times ${v}: not a list of finite seconds`);
        } else if (a === '--animation') {
            const v = value();
            args.animation = Number(v);
            if (!Number.isInteger(args.animation) || args.animation < 0) {
                fail(`--animation ${v}: not an animation index`);
            }
        } else if (a === '--vertices') {
            args.vertices = true;
        } else if (a.startsWith('--')) {
            fail(`unknown flag ${a}\n${USAGE}`);
        } else if (args.file === null) {
            args.file = a;
        } else {
            fail(`one file only (got ${args.file} and ${a})\n${USAGE}`);
        }
    }
    if (args.file === null) fail(USAGE);
    return args;
}

// ---------------------------------------------------------------------------------------------
// The validator.

async function validate(validator, file, bytes) {
    const dir = path.dirname(file);
    let report;
    try {
        report = await validator.validateBytes(new Uint8Array(bytes), {
            // The report names the file; relative URIs inside it (a .gltf's .bin) are resolved
            // by externalResourceFunction below, beside the file, as a viewer would.
            uri: path.basename(file),
            maxIssues: 0, // 0 = unlimited: the caller wants every message, not the first few
            writeTimestamp: false,
            externalResourceFunction: (uri) =>
                fs.promises
                    .readFile(path.resolve(dir, decodeURIComponent(uri)))
                    .then((b) => new Uint8Array(b)),
        });
    } catch (e) {
        // The validator rejects (rather than reports) input it cannot even classify as glTF
        // JSON or GLB. That is still a verdict on the FILE, not a harness failure: report it
        // as one error so the caller's assert_clean fails with this message.
        return {
            version: validator.version(),
            errors: 1, warnings: 0, infos: 0, hints: 0, truncated: false,
            messages: [{ code: 'VALIDATOR_REJECTED', severity: 0, pointer: null, offset: null,
                         message: String(e) }],
        };
    }
    const issues = report.issues;
    return {
        version: validator.version(),
        errors: issues.numErrors,
        warnings: issues.numWarnings,
        infos: issues.numInfos,
        hints: issues.numHints,
        truncated: issues.truncated === true,
        messages: issues.messages.map((m) => ({
            code: m.code,
            severity: m.severity,
            // A JSON pointer ("/accessors/3") for an issue in the JSON; a byte offset for one
            // in binary data (some carry both, some neither).
            pointer: m.pointer ?? null,
            offset: m.offset ?? null,
            message: m.message,
        })),
    };
}

// ---------------------------------------------------------------------------------------------
// three.js.

// Node has no file:// fetch, and three.js's FileLoader fetches a .gltf's external buffers with
// `fetch(new Request(url))`, url = the resource path we give GLTFLoader.parse + the buffer's
// URI. This minimal shim answers file: URLs from the disk and leaves every other URL (data:
// URIs, which node's fetch handles) to the real fetch. GLTFLoader needs no other global in
// node for files without images but one: FileLoader reports download progress with
// `new ProgressEvent(...)`, which node 20 lacks (node has `Event`), so a minimal ProgressEvent
// is defined where there is none. TextDecoder exists, and GLTFLoader checks `navigator` and
// `createImageBitmap` with typeof.
if (typeof globalThis.ProgressEvent === 'undefined') {
    globalThis.ProgressEvent = class ProgressEvent extends Event {
        constructor(type, init = {}) {
            super(type);
            this.lengthComputable = init.lengthComputable === true;
            this.loaded = init.loaded ?? 0;
            this.total = init.total ?? 0;
        }
    };
}
const realFetch = globalThis.fetch;
globalThis.fetch = async (input, init) => {
    const url = typeof input === 'string' ? input : input.url;
    if (url.startsWith('file:')) {
        const bytes = await fs.promises.readFile(fileURLToPath(url));
        return new Response(bytes, { status: 200 });
    }
    return realFetch(input, init);
};

function loadThree(THREE, GLTFLoader, file, bytes) {
    const loader = new GLTFLoader();
    // parse() wants an ArrayBuffer of exactly the file (a Buffer may be a view into a bigger
    // pool), and the folder URL that relative URIs resolve against, ending in '/'.
    const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    const base = pathToFileURL(path.dirname(path.resolve(file))).href + '/';
    return new Promise((resolve, reject) => loader.parse(ab, base, resolve, reject));
}

function vec(v) {
    return [v.x, v.y, v.z];
}

function allFinite(rows) {
    return rows.every((r) => r === null || r.every(Number.isFinite));
}

// JSON has no NaN or infinity (JSON.stringify writes null): a pose with a non-finite number
// says so in `nonFinite`, and the number itself is written as null.
function finiteOrNull(x) {
    return Number.isFinite(x) ? x : null;
}

function playThree(THREE, gltf, args) {
    const json = gltf.parser.json;
    const scene = gltf.scene;
    const nodeCount = (json.nodes || []).length;

    // glTF node index -> three.js object. three.js renames nodes (sanitised, made unique), so
    // names cannot be trusted; the parser's associations record which glTF node each object
    // came from. A node outside the default scene is not in gltf.scene: it stays null.
    const nodeObjects = new Array(nodeCount).fill(null);
    const inScene = new Set();
    scene.traverse((o) => inScene.add(o));
    for (const [object, mapping] of gltf.parser.associations) {
        if (object && object.isObject3D && mapping && mapping.nodes !== undefined
            && inScene.has(object)) {
            nodeObjects[mapping.nodes] = object;
        }
    }

    const skins = json.skins || [];
    const skinJoints = skins.length > 0 ? skins[0].joints.slice() : null;

    const animations = gltf.animations.map((clip) => ({
        name: clip.name,
        duration: clip.duration,
        tracks: clip.tracks.length,
    }));

    // The first skinned mesh primitive: the first node (by glTF index) with a mesh AND a skin,
    // its mesh's primitive 0. GLTFLoader makes a one-primitive mesh the node's own object, a
    // several-primitive mesh a Group of SkinnedMeshes; associations name the primitive.
    let skinned = null;
    for (let n = 0; n < nodeCount && skinned === null; n++) {
        const def = json.nodes[n];
        if (def.mesh === undefined || def.skin === undefined || nodeObjects[n] === null) continue;
        const candidates = [nodeObjects[n], ...nodeObjects[n].children];
        for (const o of candidates) {
            const m = gltf.parser.associations.get(o);
            if (o.isSkinnedMesh && m && m.meshes === def.mesh && m.primitives === 0) {
                skinned = { node: n, mesh: def.mesh, primitive: 0, object: o };
                break;
            }
        }
    }

    // The mixer plays the chosen clip at full weight. LoopOnce + clampWhenFinished: a time at
    // or past the end holds the last key (LoopRepeat would wrap the clip's last instant back
    // to its first). Each time is sampled from a fresh start (reset), so the times may come
    // in any order.
    const mixer = new THREE.AnimationMixer(scene);
    let action = null;
    if (gltf.animations.length > 0) {
        if (args.animation >= gltf.animations.length) {
            fail(`--animation ${args.animation}: the file has ${gltf.animations.length} animation(s)`);
        }
        action = mixer.clipAction(gltf.animations[args.animation]);
        action.setLoop(THREE.LoopOnce, 1);
        action.clampWhenFinished = true;
    } else if (args.animation !== 0) {
        fail(`--animation ${args.animation}: the file has no animations`);
    }

    const poses = [];
    const v = new THREE.Vector3();
    for (const t of args.times) {
        if (action !== null) {
            action.reset();
            action.play();
        }
        // No animation: the rest pose, at every time (the caller still gets one pose a time).
        mixer.setTime(t);
        scene.updateMatrixWorld(true);

        const nodes = nodeObjects.map((o) => (o === null ? null : vec(o.getWorldPosition(v))));
        const pose = { time: t, nodes };
        if (args.vertices && skinned !== null) {
            // getVertexPosition skins vertex i on the CPU exactly as three.js's shader does,
            // and returns it in the SkinnedMesh's LOCAL frame: bindMatrixInverse · Σ wᵢ ·
            // boneWorldᵢ · boneInverseᵢ · bindMatrix · v. GLTFLoader binds with the identity
            // as bindMatrix, and (bindMode 'attached') updateMatrixWorld sets
            // bindMatrixInverse = matrixWorld⁻¹, so matrixWorld · result = Σ wᵢ · jointWorldᵢ
            // · IBMᵢ · v: the glTF spec's skinned vertex, in the scene's world frame, where
            // the mesh node's own transform cancels out (the spec ignores it).
            // Vertex i is the glTF accessor's vertex i: GLTFLoader keeps the attribute order
            // (an indexed primitive keeps its index buffer; nothing is de-indexed).
            const mesh = skinned.object;
            const count = mesh.geometry.getAttribute('position').count;
            const vertices = new Array(count);
            for (let i = 0; i < count; i++) {
                mesh.getVertexPosition(i, v);
                v.applyMatrix4(mesh.matrixWorld);
                vertices[i] = vec(v);
            }
            pose.vertices = vertices;
        }
        pose.nonFinite = !(allFinite(pose.nodes) && allFinite(pose.vertices || []));
        if (pose.nonFinite) {
            pose.nodes = pose.nodes.map((p) => (p === null ? null : p.map(finiteOrNull)));
            if (pose.vertices) pose.vertices = pose.vertices.map((p) => p.map(finiteOrNull));
        }
        poses.push(pose);
    }

    return {
        version: THREE.REVISION,
        error: null,
        animations,
        skinJoints,
        skinnedMesh: skinned === null
            ? null
            : { node: skinned.node, mesh: skinned.mesh, primitive: skinned.primitive },
        poses,
    };
}

// ---------------------------------------------------------------------------------------------

async function main() {
    const args = parseArgs(process.argv.slice(2));
    let bytes;
    try {
        bytes = fs.readFileSync(args.file);
    } catch (e) {
        fail(`cannot read ${args.file}: ${e.message}`);
    }

    const validatorModule = await import('gltf-validator');
    const validator = validatorModule.default ?? validatorModule;
    const THREE = await import('three');
    const { GLTFLoader } = await import('three/addons/loaders/GLTFLoader.js');

    const report = { validator: await validate(validator, args.file, bytes) };

    let gltf = null;
    try {
        gltf = await loadThree(THREE, GLTFLoader, args.file, bytes);
    } catch (e) {
        // three.js could not load the file: that is part of the verdict, not a harness
        // failure, and the validator's part (which says why, usually) is still printed.
        const message = e && e.message ? e.message : String(e);
        report.three = { version: THREE.REVISION, error: message, animations: [], skinJoints: null,
                         skinnedMesh: null, poses: [] };
    }
    if (gltf !== null) {
        try {
            report.three = playThree(THREE, gltf, args);
        } catch (e) {
            // A file that loads but then throws while playing (e.g. a track on a missing
            // node): still the file's verdict, as above.
            const message = e && e.message ? e.message : String(e);
            report.three = { version: THREE.REVISION, error: `playing: ${message}`, animations: [],
                             skinJoints: null, skinnedMesh: null, poses: [] };
        }
    }
    process.stdout.write(JSON.stringify(report) + '\n');
}

main().catch((e) => fail(e && e.stack ? e.stack : String(e)));
