//! From a parsed scene file to a validated `Scene`: every value checked (finite,
//! in range), every asset loaded, every error naming the file, line and column.

use super::error::Locator;
use super::file::{self, ScaleFile, SceneFile, S};
use super::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The shortest animation period accepted, in seconds.
const MIN_PERIOD: f64 = 1e-6;
/// The built-in sphere's segments around at level 0 (half as many rings):
/// it lies within about 6e-4 of its radius of the true sphere, a quarter
/// pixel where it fills some 800 pixels across. Its coarser levels
/// (src/scene/lod.rs) take 1/sqrt(2) of the segments each, down to 8.
pub const SPHERE_SEGMENTS: u32 = 128;

pub(super) struct Builder<'a> {
    pub(super) loc: Locator<'a>,
    pub(super) dir: PathBuf,
    pub(super) meshes: Vec<Mesh>,
    pub(super) mesh_index: HashMap<String, usize>,
    pub(super) textures: Vec<Texture>,
    pub(super) texture_index: HashMap<PathBuf, usize>,
    /// The textures decoded from glTF images, by (file, image index).
    pub(super) decoded_index: HashMap<(PathBuf, usize), usize>,
    /// Per mesh, `Mesh::self_sight`: the built-in shapes' known answers as
    /// they load, an OBJ's worked out once when a mirror first uses it.
    pub(super) self_sights: HashMap<usize, SelfSight>,
    /// Per mesh file split into its materials' parts: each part's mesh
    /// index, name and material (read, textures loaded and warned about once
    /// however many objects use the file).
    pub(super) part_index: HashMap<PathBuf, Vec<(usize, String, Option<Material>)>>,
}

impl Scene {
    /// Reads, checks and loads a scene file and its assets.
    pub fn load(path: &Path, overrides: &RenderOverrides) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            path: path.to_path_buf(),
            position: None,
            message: format!("cannot read scene file: {e}"),
        })?;
        Self::parse(path, &text, overrides)
    }

    /// Checks and loads a scene from its text; `path` names it in messages and
    /// anchors relative asset paths.
    pub fn parse(path: &Path, text: &str, overrides: &RenderOverrides) -> Result<Scene, SceneError> {
        let loc = Locator { path, text };
        let file: SceneFile = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().replace('\n', ": ");
            match e.span() {
                Some(span) => loc.at(span, message),
                None => loc.whole(message),
            }
        })?;
        Builder {
            loc,
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            meshes: Vec::new(),
            mesh_index: HashMap::new(),
            textures: Vec::new(),
            texture_index: HashMap::new(),
            decoded_index: HashMap::new(),
            self_sights: HashMap::new(),
            part_index: HashMap::new(),
        }
        .build(file, overrides)
    }
}

impl Builder<'_> {
    pub(super) fn build(mut self, file: SceneFile, overrides: &RenderOverrides) -> Result<Scene, SceneError> {
        let imported = file.scene.as_ref().map(|s| self.gltf_scene(s)).transpose()?;
        let camera = match (&file.camera, &imported) {
            (Some(c), _) => self.camera(c)?,
            (None, Some((_, Some(c)))) => *c,
            (None, Some((_, None))) => {
                return Err(self
                    .loc
                    .whole("the [scene] glTF file has no perspective camera: give the scene a [camera]".to_string()))
            }
            (None, None) => return Err(self.loc.at(0..0, "missing field `camera`")),
        };
        let render = self.render(&file.render, overrides)?;
        let environment = match &file.environment {
            None => Environment::Color(DVec3::ZERO),
            Some(env) => self.environment(env)?,
        };
        let mut lights = file
            .lights
            .iter()
            .map(|l| self.light(l))
            .collect::<Result<Vec<_>, _>>()?;
        let mut objects = Vec::with_capacity(file.objects.len());
        if let Some((scene, _)) = imported {
            lights.extend(scene.lights);
            objects.extend(scene.objects);
        }
        let mut names: HashMap<String, std::ops::Range<usize>> = HashMap::new();
        for (i, o) in file.objects.iter().enumerate() {
            let parts = self.object(i, o)?;
            if let Some(name) = &o.get_ref().name {
                let given = name.get_ref();
                if names.contains_key(given) {
                    let (line, _) = self.loc.line_col(names[given].start);
                    return Err(self.loc.at(
                        name.span(),
                        format!("object name \"{given}\" is already used at line {line}"),
                    ));
                }
                names.insert(given.clone(), name.span());
            }
            objects.extend(parts);
        }
        // Every name is unique, the parts of imported files' too (their
        // names come from the files: a clash is reported, not renamed).
        let mut seen = std::collections::HashSet::new();
        if let Some(o) = objects.iter().find(|o| !seen.insert(o.name.as_str())) {
            return Err(self.loc.whole(format!(
                "object name \"{}\" is used twice (once by an imported file's part): rename one",
                o.name
            )));
        }
        Ok(Scene {
            path: self.loc.path.to_path_buf(),
            camera,
            render,
            ambient: environment.sh_irradiance(),
            environment,
            lights,
            objects,
            meshes: self.meshes,
            textures: self.textures,
            time: 0.0,
        })
    }

    /// `[scene] gltf`: every primitive of the file's scene as an object in
    /// place (named by its node), its lights, and its first perspective
    /// camera (which a `[camera]` overrides).
    fn gltf_scene(&mut self, s: &S<file::SceneSection>) -> Result<(ImportedScene, Option<Camera>), SceneError> {
        let g = &s.get_ref().gltf;
        let full = self.resolve(g.get_ref());
        if !full.is_file() {
            return Err(self
                .loc
                .at(g.span(), format!("glTF file not found: {}", full.display())));
        }
        let at = |e: String| self.loc.at(g.span(), format!("{}: {e}", full.display()));
        let file_scene = import::gltf_scene(&full).map_err(at)?;
        for line in &file_scene.ignored {
            log::warn!("{}: {line}", full.display());
        }
        let mut objects = Vec::with_capacity(file_scene.parts.len());
        for part in file_scene.parts {
            // Every glTF primitive has a material, the spec's default at least.
            if part.material.is_none() {
                return Err(self.loc.at(
                    g.span(),
                    format!("{}: part {} has no material", full.display(), part.name),
                ));
            }
            let (mesh, name, material) = self.imported_part(part, &full, g.span())?;
            if let Some(material) = material {
                objects.push(self.placed_object(name, mesh, material));
            }
        }
        let lights = file_scene.lights;
        let camera = file_scene.cameras.first().and_then(|c| {
            let target = c.eye + c.forward;
            (c.forward.cross(c.up).length() > 1e-6 && c.fov_y > 0.0 && c.fov_y < 180.0).then_some(Camera {
                eye: c.eye,
                target,
                up: c.up,
                fov_y: c.fov_y,
                base_eye: c.eye,
                orbit: None,
            })
        });
        Ok((ImportedScene { objects, lights }, camera))
    }

    /// A mirror's `Mesh::self_sight` (worked out once per mesh); None for
    /// other materials.
    fn mirror_self_sight(&mut self, mesh: usize, material: &Material) -> Option<SelfSight> {
        (material.kind == MaterialKind::Mirror).then(|| {
            let meshes = &self.meshes;
            self.self_sights
                .entry(mesh)
                .or_insert_with(|| meshes[mesh].self_sight())
                .clone()
        })
    }

    /// An object with the identity transform, no motion and default probe
    /// keys (`self` by the self test): a part of an imported scene, its node
    /// transform in its mesh, and what `object_part` places and keys.
    fn placed_object(&mut self, name: String, mesh: usize, material: Material) -> Object {
        let mesh_bounds = self.meshes[mesh].bounds;
        let self_sight = self.mirror_self_sight(mesh, &material);
        let self_trace = self_sight.as_ref().is_some_and(SelfSight::may_see_itself);
        let mut object = Object {
            name,
            mesh,
            object_to_world: DMat4::IDENTITY,
            material,
            bounds: mesh_bounds,
            translate: DVec3::ZERO,
            rotate_scale: DMat4::IDENTITY,
            animation: Animation::default(),
            mesh_bounds,
            probe_box: None,
            probe_update: ProbeUpdate::default(),
            probe_kind: ProbeKind::Auto,
            self_sight,
            self_trace,
            probe_center: ProbeCenter::Auto,
        };
        object.set_time(0.0);
        object
    }

    fn vec3(&self, v: &S<[f64; 3]>, what: &str) -> Result<DVec3, SceneError> {
        let a = v.get_ref();
        if a.iter().any(|x| !x.is_finite()) {
            return Err(self.loc.at(v.span(), format!("{what} must be finite, got {a:?}")));
        }
        Ok(DVec3::from_array(*a))
    }

    fn opt_vec3(&self, v: &Option<S<[f64; 3]>>, what: &str, default: DVec3) -> Result<DVec3, SceneError> {
        v.as_ref().map_or(Ok(default), |v| self.vec3(v, what))
    }

    fn color(&self, v: &Option<S<[f64; 3]>>, what: &str) -> Result<DVec3, SceneError> {
        let c = self.opt_vec3(v, what, DVec3::ONE)?;
        if c.min_element() < 0.0 {
            let span = v.as_ref().map(S::span).unwrap_or_default();
            return Err(self
                .loc
                .at(span, format!("{what} must not be negative, got {:?}", c.to_array())));
        }
        Ok(c)
    }

    fn camera(&self, c: &S<file::CameraFile>) -> Result<Camera, SceneError> {
        let f = c.get_ref();
        let eye = self.vec3(&f.eye, "camera eye")?;
        let target = self.vec3(&f.target, "camera target")?;
        let up = self.opt_vec3(&f.up, "camera up", DVec3::Y)?;
        let forward = target - eye;
        if forward.length() <= 1e-12 * eye.length().max(1.0) {
            return Err(self
                .loc
                .at(f.target.span(), "camera target must differ from camera eye"));
        }
        let up_span = f.up.as_ref().map_or(c.span(), S::span);
        let parallel = match (forward.try_normalize(), up.try_normalize()) {
            (Some(f), Some(u)) => f.cross(u).length().is_nan() || f.cross(u).length() < 1e-6,
            _ => true,
        };
        if parallel {
            return Err(self.loc.at(
                up_span,
                "camera up must be non-zero and not parallel to the view direction",
            ));
        }
        let fov_y = match &f.fov_y {
            None => 45.0,
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0 && x < 180.0) {
                    return Err(self.loc.at(
                        v.span(),
                        format!("fov_y must be between 0 and 180 degrees (exclusive), got {x}"),
                    ));
                }
                x
            }
        };
        let orbit = match &f.animate {
            None => None,
            Some(a) => a.get_ref().orbit.as_ref().map(|o| self.orbit(o)).transpose()?,
        };
        let camera = Camera {
            eye,
            target,
            up,
            fov_y,
            base_eye: eye,
            orbit,
        };
        if let Some(o) = &orbit {
            // The orbiting eye must never reach the target or line up with
            // `up`, at any angle (checked exactly, not at samples).
            if !animate::orbit_keeps_pose(o, eye, target, up, 1e-6) {
                return Err(self.loc.at(
                    c.span(),
                    "the camera's orbit takes the eye onto the target or along the up vector",
                ));
            }
        }
        Ok(camera)
    }

    /// A period in seconds: positive, finite and at least `MIN_PERIOD` (a
    /// subnormal one would turn every angle infinite).
    fn positive(&self, v: &S<f64>, what: &str) -> Result<f64, SceneError> {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(self
                .loc
                .at(v.span(), format!("{what} must be a positive finite number, got {x}")));
        }
        if x < MIN_PERIOD {
            return Err(self
                .loc
                .at(v.span(), format!("{what} must be at least {MIN_PERIOD} s, got {x}")));
        }
        Ok(x)
    }

    fn finite(&self, v: &S<f64>, what: &str) -> Result<f64, SceneError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.loc.at(v.span(), format!("{what} must be finite, got {x}")));
        }
        Ok(x)
    }

    fn axis(&self, v: &S<[f64; 3]>, what: &str) -> Result<DVec3, SceneError> {
        let a = self.vec3(v, what)?;
        // None for zero, and for lengths that under- or overflow.
        a.try_normalize().ok_or_else(|| {
            self.loc.at(
                v.span(),
                format!("{what} must not be zero (or too small or large to normalize)"),
            )
        })
    }

    fn orbit(&self, o: &S<file::OrbitFile>) -> Result<Orbit, SceneError> {
        let f = o.get_ref();
        Ok(Orbit {
            center: self.opt_vec3(&f.center, "orbit center", DVec3::ZERO)?,
            axis: match &f.axis {
                None => DVec3::Y,
                Some(a) => self.axis(a, "orbit axis")?,
            },
            period: self.positive(&f.period, "orbit period")?,
            phase: f.phase.as_ref().map_or(Ok(0.0), |p| self.finite(p, "orbit phase"))?,
        })
    }

    fn animation(&self, a: &S<file::AnimateFile>) -> Result<Animation, SceneError> {
        let f = a.get_ref();
        let spin = match &f.spin {
            None => None,
            Some(s) => Some(Spin {
                axis: self.axis(&s.get_ref().axis, "spin axis")?,
                period: self.positive(&s.get_ref().period, "spin period")?,
            }),
        };
        let bob = match &f.bob {
            None => None,
            Some(b) => Some(Bob {
                amplitude: self.finite(&b.get_ref().amplitude, "bob amplitude")?,
                period: self.positive(&b.get_ref().period, "bob period")?,
            }),
        };
        let orbit = f.orbit.as_ref().map(|o| self.orbit(o)).transpose()?;
        Ok(Animation { spin, bob, orbit })
    }

    fn render(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<RenderSettings, SceneError> {
        let mut origin = RenderOrigins::default();
        let width = self.setting(
            &r.width,
            o.width,
            "width",
            "--width",
            640,
            1..=MAX_IMAGE_SIDE as i64,
            &mut origin.width,
        )?;
        let height = self.setting(
            &r.height,
            o.height,
            "height",
            "--height",
            480,
            1..=MAX_IMAGE_SIDE as i64,
            &mut origin.height,
        )?;
        let ssaa = self.setting(
            &r.ssaa,
            o.ssaa,
            "ssaa",
            "--ssaa",
            1,
            1..=MAX_SSAA as i64,
            &mut origin.ssaa,
        )?;
        let (cube_size, cube_auto) = self.cube_size(r, o, &mut origin.cube_size)?;
        let mut bounces_origin = String::new();
        let bounces = self.setting(
            &r.bounces,
            o.bounces,
            "bounces",
            "--bounces",
            1,
            0..=MAX_BOUNCES as i64,
            &mut bounces_origin,
        )?;
        let converge = self.converge(r, o)?;
        let probe_budget = self.probe_budget(r, o)?;
        let planar_scale = self.planar_scale(r, o)?;
        let texel_pixels = self.texel_pixels(r, o)?;
        for (side, what, origin) in [(width, "width", &origin.width), (height, "height", &origin.height)] {
            if side as u64 * ssaa as u64 > MAX_IMAGE_SIDE as u64 {
                return Err(SceneError {
                    path: self.loc.path.to_path_buf(),
                    position: None,
                    message: format!(
                        "{what} {side} x ssaa {ssaa} = {} pixels is above the largest supported side {MAX_IMAGE_SIDE} ({origin})",
                        side as u64 * ssaa as u64
                    ),
                });
            }
        }
        let strategy = self.choice(
            &r.strategy,
            &o.strategy,
            "strategy",
            "--strategy",
            Strategy::NAMES,
            Strategy::parse,
        )?;
        let lookup = self.choice(&r.lookup, &o.lookup, "lookup", "--lookup", Lookup::NAMES, Lookup::parse)?;
        origin.strategy_chosen = strategy.is_some();
        let tonemap = self.choice(
            &r.tonemap,
            &o.tonemap,
            "tonemap",
            "--tonemap",
            ToneMap::NAMES,
            ToneMap::parse,
        )?;
        let display = Display {
            exposure: self.exposure(r, o)?,
            tonemap: tonemap.unwrap_or(ToneMap::Clamp),
        };
        Ok(RenderSettings {
            width,
            height,
            ssaa,
            cube_size,
            cube_auto,
            bounces,
            strategy: strategy.unwrap_or(Strategy::Multiview),
            lookup: lookup.unwrap_or(Lookup::Infinite),
            converge,
            planar_scale,
            texel_pixels,
            no_skip: o.no_skip,
            trace_in_place: o.trace_in_place,
            no_lod: o.no_lod,
            no_self: o.no_self,
            probe_budget,
            display,
            origin,
        })
    }

    /// `exposure`: finite stops within `MAX_EXPOSURE` either way (default 0).
    fn exposure(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<f64, SceneError> {
        self.number(
            (&r.exposure, o.exposure, "--exposure"),
            0.0,
            |x| x.is_finite() && x.abs() <= MAX_EXPOSURE,
            |x| format!("exposure must be a number of stops from -{MAX_EXPOSURE} to {MAX_EXPOSURE}, got {x}"),
        )
    }

    /// `cube_size`: a number, or "auto" (the flag's number wins over the
    /// file's "auto"). Returns the size and whether it is "auto".
    fn cube_size(
        &self,
        r: &file::RenderFile,
        o: &RenderOverrides,
        origin: &mut String,
    ) -> Result<(u32, bool), SceneError> {
        let (cube_number, file_auto) = match &r.cube_size {
            None => (None, false),
            Some(v) => match v.get_ref() {
                toml::Value::Integer(n) => (Some(S::new(v.span(), *n)), false),
                toml::Value::String(w) if w == "auto" => (None, true),
                other => {
                    return Err(self.loc.at(
                        v.span(),
                        format!("cube_size must be an integer or \"auto\", got {other}"),
                    ))
                }
            },
        };
        let cube_auto = o.cube_size.is_none() && (o.cube_auto || file_auto);
        let cube_size = self.setting(
            &cube_number.filter(|_| !cube_auto),
            o.cube_size,
            "cube_size",
            "--cube-size",
            if cube_auto { AUTO_CUBE_MAX } else { 256 },
            1..=MAX_IMAGE_SIDE as i64,
            origin,
        )?;
        Ok((cube_size, cube_auto))
    }

    /// `converge`: a finite number >= 0, the flag's over the file's.
    fn converge(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<Option<f64>, SceneError> {
        Ok(match (o.converge, &r.converge) {
            (Some(x), _) if !(x.is_finite() && x >= 0.0) => {
                return Err(self.flag_or_file(
                    "--converge",
                    None,
                    format!("converge must be a finite number >= 0, got {x}"),
                ))
            }
            (Some(x), _) => Some(x),
            (None, Some(v)) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x >= 0.0) {
                    return Err(self
                        .loc
                        .at(v.span(), format!("converge must be a finite number >= 0, got {x}")));
                }
                Some(x)
            }
            (None, None) => None,
        })
    }

    /// `probe_budget = { faces = N }` or `--probe-budget N`: N from
    /// `MIN_PROBE_BUDGET` to `MAX_PROBE_BUDGET`.
    fn probe_budget(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<Option<u32>, SceneError> {
        if o.probe_budget.is_none() && r.probe_budget.is_none() {
            return Ok(None);
        }
        let file = r.probe_budget.as_ref().map(|b| b.get_ref().faces.clone());
        let mut origin = String::new();
        let range = MIN_PROBE_BUDGET as i64..=MAX_PROBE_BUDGET as i64;
        let faces = self.setting(
            &file,
            o.probe_budget,
            "probe_budget faces",
            "--probe-budget",
            MIN_PROBE_BUDGET,
            range,
            &mut origin,
        )?;
        Ok(Some(faces))
    }

    /// `planar_scale`: above 0 and at most `MAX_PLANAR_SCALE` (default 1).
    fn planar_scale(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<f64, SceneError> {
        self.number(
            (&r.planar_scale, o.planar_scale, "--planar-scale"),
            1.0,
            |x| x.is_finite() && x > 0.0 && x <= MAX_PLANAR_SCALE,
            |x| format!("planar_scale must be a number above 0 and at most {MAX_PLANAR_SCALE}, got {x}"),
        )
    }

    /// `texel_pixels`: 0 (never) to `MAX_TEXEL_PIXELS` (default
    /// `DEFAULT_TEXEL_PIXELS`).
    fn texel_pixels(&self, r: &file::RenderFile, o: &RenderOverrides) -> Result<f64, SceneError> {
        self.number(
            (&r.texel_pixels, o.texel_pixels, "--texel-pixels"),
            DEFAULT_TEXEL_PIXELS,
            |x| x.is_finite() && (0.0..=MAX_TEXEL_PIXELS).contains(&x),
            |x| format!("texel_pixels must be a number from 0 (never trace for it) to {MAX_TEXEL_PIXELS}, got {x}"),
        )
    }

    /// A number `[render]` key: the flag's value (`flag`, named `flag_name`
    /// in messages) over the file's, `default` where neither gives one; one
    /// that is not `valid` is refused with `message`, at its place in the
    /// file or naming the flag.
    fn number(
        &self,
        (file, flag, flag_name): (&Option<S<f64>>, Option<f64>, &str),
        default: f64,
        valid: impl Fn(f64) -> bool,
        message: impl Fn(f64) -> String,
    ) -> Result<f64, SceneError> {
        let (x, span) = match (flag, file) {
            (Some(x), _) => (x, None),
            (None, Some(v)) => (*v.get_ref(), Some(v.span())),
            (None, None) => return Ok(default),
        };
        if !valid(x) {
            return Err(self.flag_or_file(if span.is_some() { "file" } else { flag_name }, span, message(x)));
        }
        Ok(x)
    }

    fn flag_or_file(&self, origin: &str, span: Option<std::ops::Range<usize>>, message: String) -> SceneError {
        match span {
            Some(span) if !origin.starts_with("--") => self.loc.at(span, message),
            _ => SceneError {
                path: self.loc.path.to_path_buf(),
                position: None,
                message: format!("{origin}: {message}"),
            },
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn setting(
        &self,
        file: &Option<S<i64>>,
        flag: Option<i64>,
        key: &str,
        flag_name: &str,
        default: u32,
        range: std::ops::RangeInclusive<i64>,
        origin: &mut String,
    ) -> Result<u32, SceneError> {
        let (value, span) = match (flag, file) {
            (Some(v), _) => {
                *origin = flag_name.to_string();
                (v, None)
            }
            (None, Some(v)) => {
                let (line, col) = self.loc.line_col(v.span().start);
                *origin = format!("{}:{line}:{col}", self.loc.path.display());
                (*v.get_ref(), Some(v.span()))
            }
            (None, None) => {
                *origin = format!("default {key}");
                (default as i64, None)
            }
        };
        if !range.contains(&value) {
            return Err(self.flag_or_file(
                origin,
                span,
                format!(
                    "{key} must be between {} and {}, got {value}",
                    range.start(),
                    range.end()
                ),
            ));
        }
        Ok(value as u32)
    }

    fn choice<T>(
        &self,
        file: &Option<S<String>>,
        flag: &Option<String>,
        key: &str,
        flag_name: &str,
        names: &[&str],
        parse: fn(&str) -> Option<T>,
    ) -> Result<Option<T>, SceneError> {
        let expected = names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
        if let Some(v) = flag {
            return parse(v).map(Some).ok_or_else(|| SceneError {
                path: self.loc.path.to_path_buf(),
                position: None,
                message: format!("{flag_name}: unknown {key} \"{v}\", expected one of {expected}"),
            });
        }
        match file {
            None => Ok(None),
            Some(v) => parse(v.get_ref()).map(Some).ok_or_else(|| {
                self.loc.at(
                    v.span(),
                    format!("unknown {key} \"{}\", expected one of {expected}", v.get_ref()),
                )
            }),
        }
    }

    fn environment(&mut self, e: &S<file::EnvironmentFile>) -> Result<Environment, SceneError> {
        let f = e.get_ref();
        let given = [f.color.is_some(), f.equirect.is_some(), f.faces.is_some()]
            .iter()
            .filter(|x| **x)
            .count();
        if given > 1 {
            return Err(self
                .loc
                .at(e.span(), "[environment] takes at most one of color, equirect, faces"));
        }
        if let Some(c) = &f.color {
            let c = self.color(&Some(c.clone()), "environment color")?;
            return Ok(Environment::Color(c));
        }
        if let Some(p) = &f.equirect {
            let (path, img) = self.load_environment_image(p, "environment equirect image")?;
            if img.width < 2 || img.height < 1 {
                return Err(self
                    .loc
                    .at(p.span(), format!("{}: equirect image is too small", path.display())));
            }
            return Ok(Environment::Equirect(img));
        }
        if let Some(faces) = &f.faces {
            if faces.get_ref().len() != 6 {
                return Err(self.loc.at(
                    faces.span(),
                    format!(
                        "faces needs 6 images in the order +X, -X, +Y, -Y, +Z, -Z, got {}",
                        faces.get_ref().len()
                    ),
                ));
            }
            let mut images: Vec<(PathBuf, EnvironmentImage)> = Vec::with_capacity(6);
            for name in faces.get_ref() {
                let spanned = S::new(faces.span(), name.clone());
                let (path, img) = self.load_environment_image(&spanned, "environment face image")?;
                if img.width != img.height {
                    return Err(self.loc.at(
                        faces.span(),
                        format!(
                            "{}: cube face images must be square, got {}x{}",
                            path.display(),
                            img.width,
                            img.height
                        ),
                    ));
                }
                if let Some((first_path, first)) = images.first() {
                    if img.width != first.width || img.is_hdr() != first.is_hdr() {
                        return Err(self.loc.at(
                            faces.span(),
                            format!(
                                "{}: cube face images must all be the same size and kind ({} is {}x{}{}, this one {}x{}{})",
                                path.display(),
                                first_path.display(),
                                first.width,
                                first.height,
                                if first.is_hdr() { " HDR" } else { " 8-bit" },
                                img.width,
                                img.height,
                                if img.is_hdr() { " HDR" } else { " 8-bit" },
                            ),
                        ));
                    }
                }
                images.push((path, img));
            }
            return Ok(Environment::Faces(images.into_iter().map(|(_, i)| i).collect()));
        }
        Ok(Environment::Color(DVec3::ZERO))
    }

    fn light(&self, l: &S<file::LightFile>) -> Result<Light, SceneError> {
        let f = l.get_ref();
        let color = self.color(&f.color, "light color")?;
        let intensity = match &f.intensity {
            None => 1.0,
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x >= 0.0) {
                    return Err(self.loc.at(
                        v.span(),
                        format!("light intensity must be finite and not negative, got {x}"),
                    ));
                }
                x
            }
        };
        match f.kind.get_ref().as_str() {
            "directional" => {
                if let Some(p) = &f.position {
                    return Err(self
                        .loc
                        .at(p.span(), "a directional light takes direction, not position"));
                }
                let Some(d) = &f.direction else {
                    return Err(self.loc.at(l.span(), "a directional light needs direction = [x, y, z]"));
                };
                let dir = self.vec3(d, "light direction")?;
                if dir.length() == 0.0 {
                    return Err(self.loc.at(d.span(), "light direction must not be zero"));
                }
                Ok(Light::Directional {
                    direction: dir.normalize(),
                    radiance: color * intensity,
                })
            }
            "point" => {
                if let Some(d) = &f.direction {
                    return Err(self.loc.at(d.span(), "a point light takes position, not direction"));
                }
                let Some(p) = &f.position else {
                    return Err(self.loc.at(l.span(), "a point light needs position = [x, y, z]"));
                };
                Ok(Light::Point {
                    position: self.vec3(p, "light position")?,
                    intensity: color * intensity,
                })
            }
            other => Err(self.loc.at(
                f.kind.span(),
                format!("unknown light kind \"{other}\", expected one of \"directional\", \"point\""),
            )),
        }
    }

    /// The objects an `[[object]]` makes: one, or one per part of a mesh
    /// file that brings its own materials (named "NAME/PART").
    fn object(&mut self, index: usize, o: &S<file::ObjectFile>) -> Result<Vec<Object>, SceneError> {
        let f = o.get_ref();
        let name = match &f.name {
            Some(n) if n.get_ref().trim().is_empty() => {
                return Err(self.loc.at(n.span(), "object name must not be empty"))
            }
            Some(n) => n.get_ref().clone(),
            None => format!("object {} ({})", index + 1, f.mesh.get_ref()),
        };
        let translate = self.opt_vec3(&f.translate, "translate", DVec3::ZERO)?;
        let rotate = self.opt_vec3(&f.rotate, "rotate", DVec3::ZERO)?;
        let scale = match &f.scale {
            None => DVec3::ONE,
            Some(s) => {
                let v = match *s.get_ref() {
                    ScaleFile::Uniform(x) => DVec3::splat(x),
                    ScaleFile::PerAxis(a) => DVec3::from_array(a),
                };
                if !v.is_finite() {
                    return Err(self
                        .loc
                        .at(s.span(), format!("scale must be finite, got {:?}", v.to_array())));
                }
                if v.min_element() <= 0.0 {
                    return Err(self.loc.at(
                        s.span(),
                        format!(
                            "scale must be positive on every axis, got {:?} (a zero scale flattens the object, a negative one turns it inside out)",
                            v.to_array()
                        ),
                    ));
                }
                v
            }
        };
        let own = f.material.as_ref().map(|m| self.material(m)).transpose()?;
        let animation = f
            .animate
            .as_ref()
            .map_or(Ok(Animation::default()), |a| self.animation(a))?;
        let rotate_scale = object_to_world(DVec3::ZERO, rotate, scale);
        let parts = self.parts(&f.mesh, own.is_some())?;
        if let Some(p) = &f.probe {
            let mirror = |m: &Option<Material>| own.or(*m).is_some_and(|m| m.kind == MaterialKind::Mirror);
            if !parts.iter().any(|(_, _, m)| mirror(m)) {
                return Err(self.loc.at(p.span(), "[object.probe] is for mirrors"));
            }
        }
        let single = parts.len() == 1;
        let mut objects = Vec::with_capacity(parts.len());
        for (mesh, part, file_material) in parts {
            let Some(material) = own.or(file_material) else {
                let message = if part.is_empty() {
                    format!("missing field `material`: mesh \"{}\" brings none", f.mesh.get_ref())
                } else {
                    format!(
                        "{}: part \"{part}\" has no material in the file: give the object a [object.material]",
                        f.mesh.get_ref()
                    )
                };
                return Err(self.loc.at(o.span(), message));
            };
            let name = if single { name.clone() } else { format!("{name}/{part}") };
            objects.push(self.object_part(f, name, mesh, material, (translate, rotate_scale), animation)?);
        }
        Ok(objects)
    }

    /// One object of `f`'s: its mesh, material, transform and probe keys.
    fn object_part(
        &mut self,
        f: &file::ObjectFile,
        name: String,
        mesh: usize,
        material: Material,
        (translate, rotate_scale): (DVec3, DMat4),
        animation: Animation,
    ) -> Result<Object, SceneError> {
        let mut probe_update = ProbeUpdate::default();
        let mut probe_kind = ProbeKind::Auto;
        let mut self_mode = None;
        let mut probe_center = ProbeCenter::Auto;
        let probe_box = match &f.probe {
            None => None,
            // The probe keys are a mirror's: parts of other materials skip them.
            Some(p) if material.kind == MaterialKind::Mirror => {
                let pf = p.get_ref();
                probe_update = self.probe_update(pf)?;
                probe_kind = self.probe_kind(pf, &self.meshes[mesh])?;
                self_mode = self.self_mode(pf)?;
                probe_center = self.probe_center(pf)?;
                match (&pf.box_min, &pf.box_max) {
                    (Some(lo), Some(hi)) => {
                        let (a, b) = (self.vec3(lo, "box_min")?, self.vec3(hi, "box_max")?);
                        if a.cmpge(b).any() {
                            return Err(self
                                .loc
                                .at(hi.span(), "box_max must be greater than box_min on every axis"));
                        }
                        Some(Aabb { min: a, max: b })
                    }
                    (None, None) => None,
                    _ => return Err(self.loc.at(p.span(), "[object.probe] needs both box_min and box_max")),
                }
            }
            Some(_) => None,
        };
        let mut object = self.placed_object(name, mesh, material);
        object.translate = translate;
        object.rotate_scale = rotate_scale;
        object.animation = animation;
        object.probe_box = probe_box;
        object.probe_update = probe_update;
        object.probe_kind = probe_kind;
        object.probe_center = probe_center;
        // None: "auto", as placed_object decided by the self test.
        if let Some(forced) = self_mode {
            object.self_trace = forced;
        }
        object.set_time(0.0);
        Ok(object)
    }

    /// `center = "auto" | "bounds"`.
    fn probe_center(&self, pf: &file::ProbeFile) -> Result<ProbeCenter, SceneError> {
        let Some(c) = &pf.center else {
            return Ok(ProbeCenter::Auto);
        };
        match c.get_ref().as_str() {
            "auto" => Ok(ProbeCenter::Auto),
            "bounds" => Ok(ProbeCenter::Bounds),
            other => Err(self.loc.at(
                c.span(),
                format!("unknown center \"{other}\", expected \"auto\" or \"bounds\""),
            )),
        }
    }

    /// `self = "auto" | "on" | "off"`: Some(forced), None for "auto".
    fn self_mode(&self, pf: &file::ProbeFile) -> Result<Option<bool>, SceneError> {
        let Some(m) = &pf.self_trace else { return Ok(None) };
        match m.get_ref().as_str() {
            "auto" => Ok(None),
            "on" => Ok(Some(true)),
            "off" => Ok(Some(false)),
            other => Err(self.loc.at(
                m.span(),
                format!("unknown self \"{other}\", expected \"auto\", \"on\" or \"off\""),
            )),
        }
    }

    /// `kind = "auto" | "cube" | "planar"`; "planar" only for a mesh whose
    /// vertices lie in one plane (`Mesh::flat_plane`).
    fn probe_kind(&self, pf: &file::ProbeFile, mesh: &Mesh) -> Result<ProbeKind, SceneError> {
        let Some(k) = &pf.kind else { return Ok(ProbeKind::Auto) };
        match k.get_ref().as_str() {
            "auto" => Ok(ProbeKind::Auto),
            "cube" => Ok(ProbeKind::Cube),
            "planar" => match mesh.flat_plane() {
                Ok(_) => Ok(ProbeKind::Planar),
                Err(off) => Err(self.loc.at(
                    k.span(),
                    format!(
                        "kind \"planar\" needs a flat mesh, but a vertex of {} lies {off:.3e} of its size off the plane of the others",
                        mesh.source
                    ),
                )),
            },
            other => Err(self.loc.at(
                k.span(),
                format!("unknown probe kind \"{other}\", expected \"auto\", \"cube\" or \"planar\""),
            )),
        }
    }

    fn probe_update(&self, pf: &file::ProbeFile) -> Result<ProbeUpdate, SceneError> {
        let mode = match &pf.update {
            None => UpdateMode::OnChange,
            Some(u) => match u.get_ref() {
                file::UpdateFile::Named(n) => match n.as_str() {
                    "on-change" => UpdateMode::OnChange,
                    "always" => UpdateMode::Always,
                    "once" => UpdateMode::Once,
                    other => {
                        return Err(self.loc.at(
                            u.span(),
                            format!("unknown update \"{other}\", expected \"on-change\", \"always\", \"once\" or {{ every = N }}"),
                        ))
                    }
                },
                file::UpdateFile::Every(e) => {
                    if !(1..=100_000).contains(&e.every) {
                        return Err(self
                            .loc
                            .at(u.span(), format!("update every must be 1 to 100000 frames, got {}", e.every)));
                    }
                    UpdateMode::Every(e.every as u32)
                }
            },
        };
        let slice_faces = match &pf.slice {
            None => false,
            Some(s) => match s.get_ref().as_str() {
                "faces" => true,
                "none" => false,
                other => {
                    return Err(self.loc.at(
                        s.span(),
                        format!("unknown slice \"{other}\", expected \"faces\" or \"none\""),
                    ))
                }
            },
        };
        Ok(ProbeUpdate { mode, slice_faces })
    }

    fn material(&mut self, m: &S<file::MaterialFile>) -> Result<Material, SceneError> {
        let f = m.get_ref();
        let kind = match f.kind.get_ref().as_str() {
            "unlit" => MaterialKind::Unlit,
            "lambert" => MaterialKind::Lambert,
            "mirror" => MaterialKind::Mirror,
            other => {
                return Err(self.loc.at(
                    f.kind.span(),
                    format!("unknown material kind \"{other}\", expected one of \"unlit\", \"lambert\", \"mirror\""),
                ))
            }
        };
        if kind == MaterialKind::Mirror {
            if let Some(c) = &f.color {
                return Err(self.loc.at(c.span(), "a mirror material takes tint, not color"));
            }
            if let Some(t) = &f.texture {
                return Err(self.loc.at(t.span(), "a mirror material takes no texture"));
            }
        } else if let Some(t) = &f.tint {
            return Err(self.loc.at(t.span(), "tint is for mirror materials; use color"));
        } else if let Some(r) = &f.roughness {
            return Err(self.loc.at(r.span(), "roughness is for mirror materials"));
        } else if let Some(r) = &f.fresnel {
            return Err(self.loc.at(r.span(), "fresnel is for mirror materials"));
        }
        let roughness = match &f.roughness {
            None => 0.0,
            Some(r) => {
                let v = *r.get_ref();
                if !(0.0..=1.0).contains(&v) {
                    return Err(self
                        .loc
                        .at(r.span(), format!("roughness must be between 0 and 1, got {v}")));
                }
                v
            }
        };
        let texture = match &f.texture {
            None => None,
            Some(p) => Some(self.texture(p)?),
        };
        Ok(Material {
            kind,
            color: self.color(&f.color, "material color")?,
            texture,
            tint: self.color(&f.tint, "mirror tint")?,
            roughness,
            fresnel: f.fresnel.as_ref().is_some_and(|b| *b.get_ref()),
        })
    }

    fn resolve(&self, relative: &str) -> PathBuf {
        self.dir.join(relative)
    }

    /// The meshes `m` names, each with a part name and the material its file
    /// gives it. A built-in shape, or an OBJ the scene's own material covers
    /// (`merged`), is one mesh as it always was; an OBJ without one is split
    /// by its `.mtl`; a glTF file is its primitives, with their node
    /// transforms applied.
    fn parts(&mut self, m: &S<String>, merged: bool) -> Result<Vec<(usize, String, Option<Material>)>, SceneError> {
        let lower = m.get_ref().to_ascii_lowercase();
        let gltf = lower.ends_with(".gltf") || lower.ends_with(".glb");
        if !gltf && (merged || !lower.ends_with(".obj")) {
            return Ok(vec![(self.mesh(m)?, String::new(), None)]);
        }
        let full = self.mesh_file(m)?;
        if let Some(list) = self.part_index.get(&full) {
            return Ok(list.clone());
        }
        let parts = if gltf {
            import::gltf_parts(&full)
        } else {
            import::obj_parts(&full)
        }
        .map_err(|e| self.loc.at(m.span(), format!("{}: {e}", full.display())))?;
        let list = parts
            .into_iter()
            .map(|part| self.imported_part(part, &full, m.span()))
            .collect::<Result<Vec<_>, _>>()?;
        self.part_index.insert(full, list.clone());
        Ok(list)
    }

    /// The file a mesh path names, resolved; refused when it is a folder or
    /// missing.
    fn mesh_file(&self, m: &S<String>) -> Result<PathBuf, SceneError> {
        let full = self.resolve(m.get_ref());
        if full.is_dir() {
            return Err(self
                .loc
                .at(m.span(), format!("mesh file is a directory: {}", full.display())));
        }
        if !full.is_file() {
            return Err(self
                .loc
                .at(m.span(), format!("mesh file not found: {}", full.display())));
        }
        Ok(full)
    }

    /// A part of mesh file `file` taken in: what its material cannot show
    /// warned (once: each file is read once), its material's texture loaded,
    /// its levels of detail built and its mesh added.
    fn imported_part(
        &mut self,
        mut part: import::Part,
        file: &Path,
        span: std::ops::Range<usize>,
    ) -> Result<(usize, String, Option<Material>), SceneError> {
        let material = match &part.material {
            None => None,
            Some(fm) => {
                if !fm.ignored.is_empty() {
                    log::warn!(
                        "{}: material \"{}\": not mapped, ignored: {}",
                        file.display(),
                        fm.name,
                        fm.ignored.join("; ")
                    );
                }
                Some(self.file_material(fm, file, span)?)
            }
        };
        part.mesh.lods = part.mesh.simplified_levels();
        self.meshes.push(part.mesh);
        Ok((self.meshes.len() - 1, part.name, material))
    }

    /// A file's material, its texture loaded (errors name the mesh file).
    fn file_material(
        &mut self,
        fm: &import::FileMaterial,
        file: &Path,
        span: std::ops::Range<usize>,
    ) -> Result<Material, SceneError> {
        let what = format!("texture of material \"{}\" in {}", fm.name, file.display());
        let texture = match &fm.texture {
            None => None,
            Some(import::FileTexture::Path(p)) => Some(self.texture_at(p.clone(), span, &what)?),
            Some(import::FileTexture::Decoded { image, texture }) => {
                // Once per image of the file, however many materials use it.
                let key = (file.to_path_buf(), *image);
                Some(*self.decoded_index.entry(key).or_insert_with(|| {
                    self.textures.push(texture.clone());
                    self.textures.len() - 1
                }))
            }
        };
        Ok(Material {
            kind: fm.kind,
            color: fm.color,
            texture,
            tint: fm.tint,
            roughness: fm.roughness,
            fresnel: fm.fresnel,
        })
    }

    fn mesh(&mut self, m: &S<String>) -> Result<usize, SceneError> {
        let key = m.get_ref().clone();
        if let Some(&i) = self.mesh_index.get(&key) {
            return Ok(i);
        }
        let mesh = match key.as_str() {
            "sphere" => Mesh::sphere_with_levels(SPHERE_SEGMENTS, SPHERE_SEGMENTS / 2, 8),
            "cube" => Mesh::cube(),
            "plane" => Mesh::plane(),
            path if path.to_ascii_lowercase().ends_with(".obj") => {
                let full = self.mesh_file(m)?;
                let mut mesh =
                    Mesh::load_obj(&full).map_err(|e| self.loc.at(m.span(), format!("{}: {e}", full.display())))?;
                mesh.lods = mesh.simplified_levels();
                mesh
            }
            other => {
                return Err(self.loc.at(
                    m.span(),
                    format!(
                        "unknown mesh \"{other}\", expected \"sphere\", \"cube\", \"plane\" or a path to an .obj file"
                    ),
                ))
            }
        };
        self.meshes.push(mesh);
        // The built-in shapes' answers are known (and tested against
        // `Mesh::self_sight`): a mirror ball then pays no test at load.
        if let Some(known) = self_sight::built_in(&key) {
            self.self_sights.insert(self.meshes.len() - 1, known);
        }
        self.mesh_index.insert(key, self.meshes.len() - 1);
        Ok(self.meshes.len() - 1)
    }

    /// Decodes the image `p` names (any format `image` reads, by content).
    fn decode_image(&self, p: &S<String>, what: &str) -> Result<(PathBuf, image::DynamicImage), SceneError> {
        self.decode_image_at(self.resolve(p.get_ref()), p.span(), what)
    }

    /// Decodes the image at `full` (a path already resolved), naming `span`.
    fn decode_image_at(
        &self,
        full: PathBuf,
        span: std::ops::Range<usize>,
        what: &str,
    ) -> Result<(PathBuf, image::DynamicImage), SceneError> {
        let p = S::new(span, String::new());
        if full.is_dir() {
            return Err(self
                .loc
                .at(p.span(), format!("{what} is a directory: {}", full.display())));
        }
        if !full.is_file() {
            return Err(self.loc.at(p.span(), format!("{what} not found: {}", full.display())));
        }
        let img = image::ImageReader::open(&full)
            .and_then(|r| r.with_guessed_format())
            .map_err(|e| {
                self.loc
                    .at(p.span(), format!("{}: cannot read {what}: {e}", full.display()))
            })?
            .decode()
            .map_err(|e| {
                self.loc
                    .at(p.span(), format!("{}: cannot decode {what}: {e}", full.display()))
            })?;
        Ok((full, img))
    }

    /// An 8-bit texture. A float file (`.hdr`, `.exr`) is taken as linear and
    /// encoded to sRGB (clamped to [0, 1]: an albedo is a fraction).
    fn load_image_at(&self, full: PathBuf, span: std::ops::Range<usize>, what: &str) -> Result<Texture, SceneError> {
        let p = &S::new(span.clone(), String::new());
        let (full, img) = self.decode_image_at(full, span, what)?;
        let rgba8 = if is_float(&img) {
            let linear = self.linear_texels(p, &full, &img, what)?;
            linear
                .iter()
                .flat_map(|t| {
                    let [r, g, b] = t.map(|c| env::linear_to_srgb8(c.min(1.0)));
                    [r, g, b, 255]
                })
                .collect()
        } else {
            img.to_rgba8().into_raw()
        };
        Ok(Texture {
            path: full,
            width: img.width(),
            height: img.height(),
            rgba8,
        })
    }

    /// An environment image: an 8-bit file as sRGB, a float file (`.hdr`,
    /// `.exr`) as linear radiance, whole range.
    fn load_environment_image(&self, p: &S<String>, what: &str) -> Result<(PathBuf, EnvironmentImage), SceneError> {
        let (full, img) = self.decode_image(p, what)?;
        if !is_float(&img) {
            let rgba = img.to_rgba8();
            let tex = Texture {
                path: full.clone(),
                width: rgba.width(),
                height: rgba.height(),
                rgba8: rgba.into_raw(),
            };
            return Ok((full, EnvironmentImage::from_texture(&tex)));
        }
        let linear = self.linear_texels(p, &full, &img, what)?;
        let over = linear.iter().flatten().filter(|&&c| c > MAX_HALF).count();
        if over > 0 {
            log::warn!(
                "{}: {over} value(s) above {MAX_HALF} (the largest half float) are clamped to it",
                full.display()
            );
        }
        Ok((full, EnvironmentImage::from_linear(img.width(), img.height(), &linear)))
    }

    /// A float image's linear RGB texels, refusing NaN, infinity and
    /// negative values with the texel's place.
    fn linear_texels(
        &self,
        p: &S<String>,
        full: &Path,
        img: &image::DynamicImage,
        what: &str,
    ) -> Result<Vec<[f32; 3]>, SceneError> {
        let rgb = img.to_rgb32f();
        let width = rgb.width();
        let texels: Vec<[f32; 3]> = rgb.pixels().map(|p| p.0).collect();
        if let Some((i, t)) = texels
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|c| !(c.is_finite() && *c >= 0.0)))
        {
            return Err(self.loc.at(
                p.span(),
                format!(
                    "{}: {what} texel ({}, {}) is {:?}; radiance must be finite and not negative",
                    full.display(),
                    i as u32 % width,
                    i as u32 / width,
                    t
                ),
            ));
        }
        Ok(texels)
    }

    fn texture(&mut self, p: &S<String>) -> Result<usize, SceneError> {
        self.texture_at(self.resolve(p.get_ref()), p.span(), "texture")
    }

    /// The texture at `full` (loaded once), its errors at `span`.
    fn texture_at(&mut self, full: PathBuf, span: std::ops::Range<usize>, what: &str) -> Result<usize, SceneError> {
        if let Some(&i) = self.texture_index.get(&full) {
            return Ok(i);
        }
        let tex = self.load_image_at(full.clone(), span, what)?;
        self.textures.push(tex);
        self.texture_index.insert(full, self.textures.len() - 1);
        Ok(self.textures.len() - 1)
    }
}

/// The objects and lights a `[scene] gltf` brings.
struct ImportedScene {
    objects: Vec<Object>,
    lights: Vec<Light>,
}

/// True for an image decoded from a float format (Radiance `.hdr`, OpenEXR):
/// linear values, whole range.
fn is_float(img: &image::DynamicImage) -> bool {
    matches!(img.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F)
}
