//! Two real glTF clients, for the tests that write glTF files: the Khronos glTF-Validator and
//! three.js, run by `tools/gltf-check/check.mjs` under node (one process per checked file).
//!
//! Why real clients and not vkskin's own reader: a file that vkskin writes and vkskin reads back
//! proves only that the two halves agree with each other. The validator knows the format's rules
//! (weights that sum to 1, inverse bind matrices whose last row is 0 0 0 1, key times strictly
//! increasing ...); three.js plays the file as a viewer would, so comparing its joints and its
//! CPU-skinned vertices with vkskin's proves the file MEANS what vkskin meant.
//!
//! [`clients`] is `None` (with a printed skip notice, like [`super::assets`]) where node or the
//! npm packages are missing, as in a user's clone that never ran `scripts/deps.sh`. With
//! `VKSKIN_REQUIRE_CLIENTS` set (CI sets it in `.ci/run`) a missing client panics instead, so a
//! green CI run can never be one that silently checked nothing.

use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The folder of `check.mjs`, its `package-lock.json` and (after `scripts/deps.sh`) its
/// `node_modules`.
pub fn tool_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tools/gltf-check")
}

/// The clients, ready to run: node answered, and `node_modules` holds the locked packages.
#[derive(Clone, Debug)]
pub struct Clients {
    script: PathBuf,
    /// `node --version`, for messages.
    pub node_version: String,
}

/// Why the clients cannot run here (`None`: they can).
fn missing() -> Result<String, String> {
    let version = match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
        Ok(o) => return Err(format!("`node --version` failed ({})", o.status)),
        Err(e) => return Err(format!("no `node` on PATH ({e})")),
    };
    let dir = tool_dir();
    for package in ["gltf-validator", "three"] {
        let p = dir.join("node_modules").join(package).join("package.json");
        if !p.is_file() {
            return Err(format!("no {}", p.display()));
        }
    }
    // scripts/deps.sh leaves a copy of the lock it installed from; a different lock (a version
    // bump pulled since) means the installed packages are not the pinned ones.
    let lock = std::fs::read(dir.join("package-lock.json")).map_err(|e| format!("lock: {e}"))?;
    let stamp = dir.join("node_modules/.vkskin-package-lock.json");
    if std::fs::read(&stamp).ok().as_deref() != Some(&lock[..]) {
        return Err(format!(
            "{} was not installed from the current package-lock.json",
            dir.join("node_modules").display()
        ));
    }
    Ok(version)
}

/// The clients, or `None` and a skip notice naming `what` (the test that needed them).
/// Panics instead of skipping where `VKSKIN_REQUIRE_CLIENTS` is set and not empty.
pub fn clients(what: &str) -> Option<Clients> {
    match missing() {
        Ok(node_version) => Some(Clients {
            script: tool_dir().join("check.mjs"),
            node_version,
        }),
        Err(why) => {
            let required =
                std::env::var_os("VKSKIN_REQUIRE_CLIENTS").is_some_and(|v| !v.is_empty());
            assert!(
                !required,
                "VKSKIN_REQUIRE_CLIENTS is set but the glTF clients cannot run ({why}): run \
                 scripts/deps.sh (it installs node and tools/gltf-check/node_modules); needed by \
                 {what}"
            );
            eprintln!(
                "skipped {what}: the glTF clients cannot run ({why}); run scripts/deps.sh, or \
                 set VKSKIN_REQUIRE_CLIENTS=1 to make this a failure"
            );
            None
        }
    }
}

impl Clients {
    /// Both clients on `file` (`.glb`, or `.gltf` with its buffers beside it), animation 0
    /// sampled at `times` (seconds); with `vertices`, the first skinned mesh primitive's
    /// vertices as three.js skins them. Panics when the harness itself fails; a file with
    /// errors is a normal [`Report`] (assert on it).
    pub fn check(&self, file: &Path, times: &[f64], vertices: bool) -> Report {
        self.check_animation(file, 0, times, vertices)
    }

    /// [`Clients::check`] playing animation `animation` (an index into the file's
    /// `animations`).
    pub fn check_animation(
        &self,
        file: &Path,
        animation: usize,
        times: &[f64],
        vertices: bool,
    ) -> Report {
        // `{}` of an f64 is its shortest exact decimal, which JavaScript's Number() reads back
        // as the same double: the time three.js samples is bit for bit the one asked for.
        let times: Vec<String> = times.iter().map(|t| format!("{t}")).collect();
        let mut cmd = Command::new("node");
        cmd.arg(&self.script)
            .arg(file)
            .arg("--times")
            .arg(times.join(","))
            .arg("--animation")
            .arg(animation.to_string());
        if vertices {
            cmd.arg("--vertices");
        }
        let out = cmd
            .output()
            .unwrap_or_else(|e| panic!("running node {}: {e}", self.script.display()));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "gltf-check failed on {} ({}): {stderr}",
            file.display(),
            out.status
        );
        if !stderr.trim().is_empty() {
            // three.js's console warnings: shown when the test fails (the harness captures it).
            eprintln!("gltf-check on {}: {}", file.display(), stderr.trim());
        }
        let raw: RawReport = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!(
                "gltf-check on {} printed no report ({e}): {}",
                file.display(),
                String::from_utf8_lossy(&out.stdout)
            )
        });
        raw.into()
    }
}

/// What the two clients said about one file.
#[derive(Clone, Debug)]
pub struct Report {
    pub validator: Validation,
    pub three: Three,
}

impl Report {
    /// The validator found no error and no warning, and three.js loaded the file.
    pub fn assert_clean(&self, file: &Path) {
        self.validator.assert_clean(file);
        self.three.assert_loaded(file);
    }
}

/// The Khronos glTF-Validator's verdict.
#[derive(Clone, Debug, Deserialize)]
pub struct Validation {
    pub version: String,
    pub errors: usize,
    pub warnings: usize,
    pub infos: usize,
    pub hints: usize,
    /// The validator stopped listing messages (check.mjs asks for all: never, in practice).
    pub truncated: bool,
    pub messages: Vec<Message>,
}

/// One validator message.
#[derive(Clone, Debug, Deserialize)]
pub struct Message {
    /// The validator's issue code, e.g. `ACCESSOR_INVALID_FLOAT`.
    pub code: String,
    /// 0 error, 1 warning, 2 info, 3 hint.
    pub severity: u8,
    /// Where in the JSON (`/accessors/3`), for an issue in the JSON.
    pub pointer: Option<String>,
    /// Where in the binary data (a byte offset), for an issue there.
    pub offset: Option<u64>,
    pub message: String,
}

impl std::fmt::Display for Message {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let severity = ["error", "warning", "info", "hint"]
            .get(self.severity as usize)
            .copied()
            .unwrap_or("?");
        write!(f, "{severity} {}", self.code)?;
        if let Some(p) = &self.pointer {
            write!(f, " at {p}")?;
        }
        if let Some(o) = self.offset {
            write!(f, " at byte {o}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl Validation {
    /// Panics, listing every error and every warning (code, pointer, message), unless there
    /// are none. Infos and hints (unused objects, a missing `bufferView.target` ...) pass.
    pub fn assert_clean(&self, file: &Path) {
        let bad: Vec<String> = self
            .messages
            .iter()
            .filter(|m| m.severity <= 1)
            .map(|m| format!("  {m}"))
            .collect();
        assert!(
            self.errors == 0 && self.warnings == 0 && bad.is_empty(),
            "glTF-Validator {}: {} error(s), {} warning(s) in {}:\n{}",
            self.version,
            self.errors,
            self.warnings,
            file.display(),
            bad.join("\n")
        );
    }

    /// The messages with this code.
    pub fn with_code(&self, code: &str) -> Vec<&Message> {
        self.messages.iter().filter(|m| m.code == code).collect()
    }
}

/// What three.js made of the file.
#[derive(Clone, Debug)]
pub struct Three {
    /// three.js's `REVISION` (e.g. "187").
    pub version: String,
    /// Why GLTFLoader could not load the file (or playing it threw); `None`: it loaded.
    pub error: Option<String>,
    pub animations: Vec<Animation>,
    /// The first skin's `joints` (glTF node indices), when the file has a skin.
    pub skin_joints: Option<Vec<usize>>,
    /// Which glTF node, mesh and primitive `Pose::vertices` come from.
    pub skinned_mesh: Option<SkinnedMesh>,
    /// One pose per asked time, in the asked order.
    pub poses: Vec<Pose>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct Animation {
    /// three.js's clip name (the glTF animation's name, or `animation_N`).
    pub name: String,
    /// Seconds: the last key time over all channels.
    pub duration: f64,
    pub tracks: usize,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub struct SkinnedMesh {
    pub node: usize,
    pub mesh: usize,
    pub primitive: usize,
}

/// The scene at one time.
#[derive(Clone, Debug)]
pub struct Pose {
    pub time: f64,
    /// Indexed by glTF node: its world position; `None` for a node not in the default scene.
    pub nodes: Vec<Option<[f32; 3]>>,
    /// The first skinned mesh primitive's vertices, in the glTF accessor's order, in the
    /// scene's world frame (Σ wᵢ · jointWorldᵢ · IBMᵢ · v: the mesh node's own transform is
    /// ignored, as the spec says); `None` unless asked for and there is a skinned mesh.
    pub vertices: Option<Vec<[f32; 3]>>,
    /// Some number was NaN or infinite (JSON cannot carry them: they read as NaN here).
    pub non_finite: bool,
}

impl Three {
    /// Panics with three.js's error where it could not load (or play) the file.
    pub fn assert_loaded(&self, file: &Path) {
        if let Some(e) = &self.error {
            panic!(
                "three.js r{} could not load {}: {e}",
                self.version,
                file.display()
            );
        }
    }

    /// Every glTF node's world position in pose `pose` (`None`: not in the scene).
    pub fn node_positions(&self, pose: usize) -> Vec<Option<[f32; 3]>> {
        self.poses[pose].nodes.clone()
    }

    /// The skinned vertices of pose `pose` (panics where they were not asked for or the file
    /// has no skinned mesh).
    pub fn vertices(&self, pose: usize) -> &[[f32; 3]] {
        self.poses[pose]
            .vertices
            .as_deref()
            .expect("three.js vertices: pass vertices = true, on a file with a skinned mesh")
    }
}

// The JSON as check.mjs prints it; numbers that were not finite arrive as `null`.

#[derive(Deserialize)]
struct RawReport {
    validator: Validation,
    three: RawThree,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct RawThree {
    version: String,
    error: Option<String>,
    animations: Vec<Animation>,
    skin_joints: Option<Vec<usize>>,
    skinned_mesh: Option<SkinnedMesh>,
    poses: Vec<RawPose>,
}

type RawVec3 = [Option<f64>; 3];

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct RawPose {
    time: f64,
    nodes: Vec<Option<RawVec3>>,
    vertices: Option<Vec<RawVec3>>,
    non_finite: bool,
}

fn vec3(v: RawVec3) -> [f32; 3] {
    v.map(|c| c.map_or(f32::NAN, |x| x as f32))
}

impl From<RawReport> for Report {
    fn from(r: RawReport) -> Report {
        let t = r.three;
        Report {
            validator: r.validator,
            three: Three {
                version: t.version,
                error: t.error,
                animations: t.animations,
                skin_joints: t.skin_joints,
                skinned_mesh: t.skinned_mesh,
                poses: t
                    .poses
                    .into_iter()
                    .map(|p| Pose {
                        time: p.time,
                        nodes: p.nodes.into_iter().map(|n| n.map(vec3)).collect(),
                        vertices: p.vertices.map(|v| v.into_iter().map(vec3).collect()),
                        non_finite: p.non_finite,
                    })
                    .collect(),
            },
        }
    }
}
