//! The groom viewer in the browser (`hairgen view DIR`): a page that orbits the strands over the
//! head with three.js, served from 127.0.0.1.
//!
//! The page (`viewer/index.html`, `viewer/viewer.js`) and three.js (`viewer/vendor/`, vendored
//! from the npm registry by `cargo xtask vendor-viewer`, MIT, see its `MANIFEST.json`) are
//! embedded in the binary, so the viewer works offline. It loads one GLB (`groom.glb`): the
//! strands in hair-groom's line-set layout ([`hair_groom::io::glb`]: one `LINES` primitive, one
//! draw call) and the head as a grey triangle mesh. The groom of an output folder is in the bust
//! frame, so the head is the bundled bust template unless the caller passes another mesh.
//!
//! The GLB is built in memory from the folder's groom file (the first of [`GROOM_FILES`] there)
//! unless the folder holds `viewer/groom.glb` (what [`Site::export`] writes). Nothing is written
//! into the folder by serving it. Pages opened from `file://` cannot `fetch()` their data in
//! Chromium, which is why the viewer is served rather than written beside every output.
//!
//! URLs: `/` (the page), `/viewer.js`, `/vendor/*.js`, `/groom.glb`, `/cameras.json` (the
//! folder's `views/cameras.json`, for `?view=NAME`). Everything else is 404; no path reaches the
//! file system.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;
use hair_groom::Groom;
use hair_groom::io::glb::{self, TriangleMesh};
use hair_mesh::{TriMesh, Validation};

use crate::pipeline::PipelineError;

/// The page.
pub const INDEX_HTML: &str = include_str!("../viewer/index.html");
/// The page's script.
pub const VIEWER_JS: &str = include_str!("../viewer/viewer.js");
/// three.js's ES-module build (imports `./three.core.js`).
pub const THREE_MODULE_JS: &str = include_str!("../viewer/vendor/three.module.js");
/// three.js's core module.
pub const THREE_CORE_JS: &str = include_str!("../viewer/vendor/three.core.js");
/// three.js's `OrbitControls` (imports `three`, resolved by the page's import map).
pub const ORBIT_CONTROLS_JS: &str = include_str!("../viewer/vendor/OrbitControls.js");
/// three.js's licence (MIT).
pub const THREE_LICENSE: &str = include_str!("../viewer/vendor/LICENSE");
/// Where the vendored files come from (package, version, sha256).
pub const VENDOR_MANIFEST: &str = include_str!("../viewer/vendor/MANIFEST.json");
/// The bundled bust template's mesh (the head the groom of an output folder grows on).
const BUST_OBJ: &[u8] = include_bytes!("../../../fixtures/bust/bust.obj");

/// Most triangles of the head put into the viewer's GLB; a finer mesh is thinned by vertex
/// clustering.
pub const MAX_HEAD_TRIANGLES: usize = 200_000;

/// Groom files looked for in an output folder, in this order: the first ones keep guides,
/// origins and colours, `.hair` is the quickest to read, the text and research formats come last.
pub const GROOM_FILES: [&str; 7] = [
    "strands.ply",
    "strands.abc",
    "strands.hair",
    "strands.usda",
    "strands.data",
    "strands.bin",
    "strands.obj",
];

/// A cached viewer GLB inside an output folder (written by [`Site::export`]).
pub const CACHED_GLB: &str = "viewer/groom.glb";

/// The groom file of an output folder: the first of [`GROOM_FILES`] present.
pub fn find_groom_file(dir: &Path) -> Result<PathBuf, PipelineError> {
    if !dir.is_dir() {
        return Err(PipelineError::input(
            dir.display(),
            "no such folder (pass a `hairgen reconstruct` output folder)",
        ));
    }
    GROOM_FILES
        .iter()
        .map(|f| dir.join(f))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            PipelineError::input(
                dir.display(),
                format!("no groom file (looked for {})", GROOM_FILES.join(", ")),
            )
        })
}

/// The bundled bust template's mesh.
pub fn bundled_head() -> Result<TriMesh, PipelineError> {
    hair_mesh::io::read_obj_from(BUST_OBJ, None, Validation::Strict)
        .map(|(m, _)| m)
        .map_err(|e| PipelineError::Internal(format!("bundled bust: {e}")))
}

/// `mesh` with at most [`MAX_HEAD_TRIANGLES`] triangles (vertex clustering on a grid whose cell
/// doubles until it fits).
pub fn limit_triangles(mesh: &TriMesh) -> Result<Cow<'_, TriMesh>, PipelineError> {
    if mesh.face_count() <= MAX_HEAD_TRIANGLES {
        return Ok(Cow::Borrowed(mesh));
    }
    let (lo, hi) = mesh
        .positions()
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let mut cell = (hi - lo).length() / 2000.0;
    loop {
        let thin = hair_align::repair::cluster_vertices(mesh, cell)
            .map_err(|e| PipelineError::input("--head", format!("thinning the mesh: {e}")))?;
        if thin.face_count() <= MAX_HEAD_TRIANGLES {
            return Ok(Cow::Owned(thin));
        }
        cell *= 2.0;
    }
}

/// The viewer's GLB: the strands ([`hair_groom::io::glb`]) and, when given, the head as a grey
/// triangle mesh named `head` (at most [`MAX_HEAD_TRIANGLES`]).
pub fn viewer_glb(groom: &Groom, head: Option<&TriMesh>) -> Result<Vec<u8>, PipelineError> {
    let head = head.map(limit_triangles).transpose()?;
    let normals = head.as_deref().map(hair_mesh::differential::vertex_normals);
    let meshes: Vec<TriangleMesh<'_>> = head
        .as_deref()
        .zip(normals.as_deref())
        .map(|(m, n)| TriangleMesh {
            name: "head",
            positions: m.positions(),
            normals: Some(n),
            triangles: m.triangles(),
            color: [0.6, 0.6, 0.6, 1.0],
        })
        .into_iter()
        .collect();
    glb::to_bytes(groom, &meshes).map_err(|e| PipelineError::Internal(format!("viewer GLB: {e}")))
}

/// What a [`Site`] shows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SiteInfo {
    /// Where the strands came from (a groom file or a cached GLB).
    pub source: PathBuf,
    /// Strands and points, when the groom was read (not for a cached GLB).
    pub counts: Option<(usize, usize)>,
    /// Bytes of the GLB.
    pub glb_bytes: usize,
    /// Whether the folder has `views/cameras.json` (for `?view=NAME`).
    pub cameras: bool,
}

/// The files the viewer serves, by URL path.
#[derive(Clone, Debug)]
pub struct Site {
    files: BTreeMap<&'static str, (&'static str, Arc<[u8]>)>,
}

const STATIC_FILES: [(&str, &str, &str); 6] = [
    ("/index.html", "text/html; charset=utf-8", INDEX_HTML),
    ("/viewer.js", "text/javascript; charset=utf-8", VIEWER_JS),
    (
        "/vendor/three.module.js",
        "text/javascript; charset=utf-8",
        THREE_MODULE_JS,
    ),
    (
        "/vendor/three.core.js",
        "text/javascript; charset=utf-8",
        THREE_CORE_JS,
    ),
    (
        "/vendor/OrbitControls.js",
        "text/javascript; charset=utf-8",
        ORBIT_CONTROLS_JS,
    ),
    (
        "/vendor/LICENSE",
        "text/plain; charset=utf-8",
        THREE_LICENSE,
    ),
];

impl Site {
    /// The page with this GLB and, optionally, a `cameras.json`.
    pub fn new(glb: Vec<u8>, cameras_json: Option<Vec<u8>>) -> Site {
        let mut files = BTreeMap::new();
        for (path, mime, text) in STATIC_FILES {
            files.insert(path, (mime, Arc::from(text.as_bytes())));
        }
        files.insert(
            "/vendor/MANIFEST.json",
            ("application/json", Arc::from(VENDOR_MANIFEST.as_bytes())),
        );
        files.insert("/groom.glb", ("model/gltf-binary", Arc::from(glb)));
        if let Some(c) = cameras_json {
            files.insert("/cameras.json", ("application/json", Arc::from(c)));
        }
        Site { files }
    }

    /// The site of an output folder: `viewer/groom.glb` when present, else a GLB built from the
    /// folder's groom file ([`find_groom_file`]) and `head`; `views/cameras.json` when present.
    pub fn from_dir(dir: &Path, head: Option<&TriMesh>) -> Result<(Site, SiteInfo), PipelineError> {
        if !dir.is_dir() {
            return Err(PipelineError::input(
                dir.display(),
                "no such folder (pass a `hairgen reconstruct` output folder)",
            ));
        }
        let cached = dir.join(CACHED_GLB);
        let (glb, source, counts) = if cached.is_file() {
            let bytes =
                std::fs::read(&cached).map_err(|e| PipelineError::input(cached.display(), e))?;
            if bytes.get(..4) != Some(b"glTF") {
                return Err(PipelineError::input(
                    cached.display(),
                    "not a GLB file (no glTF magic)",
                ));
            }
            (bytes, cached, None)
        } else {
            let file = find_groom_file(dir)?;
            let groom = hair_groom::read_groom(&file)
                .map_err(|e| PipelineError::input(file.display(), e))?;
            let counts = (groom.strand_count(), groom.point_count());
            (viewer_glb(&groom, head)?, file, Some(counts))
        };
        let cameras_path = dir.join("views/cameras.json");
        let cameras = if cameras_path.is_file() {
            Some(
                std::fs::read(&cameras_path)
                    .map_err(|e| PipelineError::input(cameras_path.display(), e))?,
            )
        } else {
            None
        };
        let info = SiteInfo {
            source,
            counts,
            glb_bytes: glb.len(),
            cameras: cameras.is_some(),
        };
        Ok((Site::new(glb, cameras), info))
    }

    /// The content type and bytes served at a URL path (`/` is `/index.html`; a query string is
    /// ignored).
    pub fn get(&self, url: &str) -> Option<(&'static str, &[u8])> {
        let path = url.split(['?', '#']).next().unwrap_or("");
        let path = if path == "/" { "/index.html" } else { path };
        self.files
            .get(path)
            .map(|(mime, bytes)| (*mime, &bytes[..]))
    }

    /// Writes the site as static files into `dir` (created if needed): `index.html`,
    /// `viewer.js`, `vendor/…`, `groom.glb` and `cameras.json` when known. Any static HTTP server
    /// can then serve that folder; `hairgen view` reuses `DIR/viewer/groom.glb`.
    pub fn export(&self, dir: &Path) -> Result<(), PipelineError> {
        for (path, (_, bytes)) in &self.files {
            let file = dir.join(path.trim_start_matches('/'));
            if let Some(parent) = file.parent() {
                std::fs::create_dir_all(parent).map_err(|e| PipelineError::write(parent, e))?;
            }
            std::fs::write(&file, bytes).map_err(|e| PipelineError::write(&file, e))?;
        }
        Ok(())
    }
}

/// An HTTP server on 127.0.0.1 that serves a [`Site`].
pub struct Server {
    inner: Arc<tiny_http::Server>,
    port: u16,
}

/// Stops a [`Server::serve`] loop from another thread.
#[derive(Clone)]
pub struct Stopper(Arc<tiny_http::Server>);

impl Stopper {
    /// Makes `serve` return after the request it is answering, if any.
    pub fn stop(&self) {
        self.0.unblock();
    }
}

/// Listens on `127.0.0.1:port` (`0`: a free port the system picks).
pub fn bind(port: u16) -> Result<Server, PipelineError> {
    let addr = format!("127.0.0.1:{port}");
    let server = tiny_http::Server::http(&addr).map_err(|e| {
        PipelineError::input(
            format!("--port {port}"),
            format!(
                "cannot listen on {addr}: {e}{}",
                if port == 0 {
                    ""
                } else {
                    " (is another program using that port? --port 0 picks a free one)"
                }
            ),
        )
    })?;
    let port = server
        .server_addr()
        .to_ip()
        .map(|a| a.port())
        .ok_or_else(|| PipelineError::Internal(format!("{addr}: not an IP listener")))?;
    Ok(Server {
        inner: Arc::new(server),
        port,
    })
}

impl Server {
    /// The port listened on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://127.0.0.1:{}/", self.port)
    }

    /// A handle that ends [`Server::serve`].
    pub fn stopper(&self) -> Stopper {
        Stopper(Arc::clone(&self.inner))
    }

    /// Answers requests one at a time until [`Stopper::stop`]: `GET` / `HEAD` of the site's
    /// paths, 404 for other paths, 405 for other methods.
    pub fn serve(&self, site: &Site) {
        for mut request in self.inner.incoming_requests() {
            // The body of a GET is ignored; drain a small one so keep-alive stays in step.
            let mut sink = [0u8; 1024];
            let _ = request.as_reader().read(&mut sink);
            let method = request.method().clone();
            let head = method == tiny_http::Method::Head;
            let response = if method != tiny_http::Method::Get && !head {
                text_response(405, "only GET and HEAD are served\n")
            } else if let Some((mime, bytes)) = site.get(request.url()) {
                let body: &[u8] = if head { &[] } else { bytes };
                tiny_http::Response::new(
                    tiny_http::StatusCode(200),
                    vec![
                        header("Content-Type", mime),
                        header("Cache-Control", "no-store"),
                    ],
                    std::io::Cursor::new(body),
                    Some(bytes.len()),
                    None,
                )
            } else {
                text_response(404, "not found\n")
            };
            // A client that went away is its own business.
            let _ = request.respond(response);
        }
    }
}

fn header(name: &str, value: &str) -> tiny_http::Header {
    // Both are ASCII constants of ours, which tiny_http always accepts.
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes())
        .unwrap_or_else(|_| unreachable!("ASCII header {name}: {value}"))
}

fn text_response(
    code: u16,
    text: &'static str,
) -> tiny_http::Response<std::io::Cursor<&'static [u8]>> {
    tiny_http::Response::new(
        tiny_http::StatusCode(code),
        vec![header("Content-Type", "text/plain; charset=utf-8")],
        std::io::Cursor::new(text.as_bytes()),
        Some(text.len()),
        None,
    )
}
