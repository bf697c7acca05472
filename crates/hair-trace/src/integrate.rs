//! The streamline integrator: RK2 (midpoint) steps through the field with the stop rules.
//!
//! One step from `x` with heading `h` and step length `s`:
//!
//! ```text
//! k₁ = d(x, h)            x_m = x + ½ s k₁
//! k₂ = d(x_m, k₁)         x'  = x + s k₂          h' = k₂
//! ```
//!
//! where `d` is the direction the strand follows (see [`crate::field`] and [`crate::Blend`]):
//! - [`crate::Blend::Oriented`], the paper's: `d(x, h) = σ o(x)`, the oriented field itself with
//!   the half's sense `σ`: `+1` from a root toward the tip and on the tip side of a gap-filled
//!   strand, `−1` on its scalp side (traced from the seed toward the root). `d` does not depend
//!   on `h`, so the field can reverse under the strand; where it does, `k₁ · h < 0` or
//!   `k₂ · h < 0`, the strand stops ([`StopReason::AgainstField`]);
//! - [`crate::Blend::Aligned`] (the default; a departure from the paper): `d(x, h) = o(x, h)`,
//!   the blend with every sample sign-aligned to `h`, which never points against `h`: the strand
//!   keeps the sense it started with whatever the field's signs;
//! - [`crate::Blend::Guided`]: `d(x, h) = o(x, r)`, the aligned blend with every sample
//!   sign-aligned to `r = normalize(h + λ ⊥)`, `⊥` the unit vector across `h` toward which the
//!   oriented field `σ m(x)` leans (`r = h` when it leans by less than 0.05); where `σ m · h`
//!   falls below `cos(against_deg)` the strand stops ([`StopReason::AgainstField`]).
//!
//! Stops, in the order tested: the field is undefined at `x` or `x_m` ([`StopReason::NoField`]);
//! (oriented only) `k₁` or `k₂` points against `h` ([`StopReason::AgainstField`]); `∠(h, k₂)`
//! exceeds the turn limit ([`StopReason::SharpTurn`]); `x'` is inside the bust
//! ([`StopReason::EnteredBust`]); `x'` is outside Ω past the root grace length
//! ([`StopReason::LeftHair`]); the arc length reached the maximum ([`StopReason::MaxLength`], the
//! last step is shortened to land on it exactly).
//! On a boundary stop the segment `x → x'` is bisected so that the last point lies within
//! `s / 2ⁿ` of the boundary (inside). Rejected points are never stored.
//!
//! **Sliding** (when the domain knows Ω's signed distance φ and `sin_slide > 0`): a step that
//! leaves Ω at a shallow angle, `k₂ · n < sin_slide` with `n = ∇φ / |∇φ|` at `x'` (central
//! differences, spacing `s / 4`), is replaced by the step along the boundary,
//! `t = normalize(k₂ − (k₂·n) n)`, `x' = x + s t`, pulled back inside along `n` by
//! `φ(x') + s / 50` when it is still outside; the strand goes on from there (heading `t`). A
//! steep exit, or a slid point that is still rejected, stops the strand as above. Before that,
//! inside the outer band `−d < φ(x') ` (`d` = `slide_depth`) a step moving outward at a
//! shallow angle (`0 < k₂·n < sin_slide`) is turned along the level set, `x' = x + s t`: strands
//! that run along the surface stay about `d` under it instead of riding Ω's skin.
//!
//! **Where a slide ends.** A *slide* is a run of sliding steps (turned along the level set or
//! slid along the boundary) with gaps shorter than `slide_gap` (2 r). On each sliding step to
//! `x'` with boundary normal `n`, before `x'` is stored, the strand stops:
//! - [`StopReason::Hairline`]: `x' − p n` is inside the bust (`p` = `hairline_probe`): Ω is
//!   thinner than that under the strand, its edge against the skin (the front hairline, the
//!   nape under a ponytail); hair does not slide along the skin;
//! - [`StopReason::TurnedBack`]: `∠(h', h₀) > slide_turn` with `h₀` the heading before the
//!   slide's first sliding step: the strand loops on a boundary the field leaves at a shallow
//!   angle;
//! - [`StopReason::SlideLimit`]: the slide's arc length exceeds `max_slide_length`.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::field::{FieldCache, FieldSampler};
use crate::{Blend, Domain};

/// Why a strand (or one half of a gap-filled strand) stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StopReason {
    /// The next point was outside the hair volume Ω.
    LeftHair,
    /// The next point was inside the bust.
    EnteredBust,
    /// One step turned by more than the limit.
    SharpTurn,
    /// The strand reached the maximum length.
    MaxLength,
    /// No orientation was defined (no sample within `r` under `Fallback::Stop`, or the blend
    /// cancelled).
    NoField,
    /// A strand sliding along Ω's boundary reached the hairline: the bust lies just inward of
    /// it (`slide_hairline_factor`).
    Hairline,
    /// A sliding strand turned back: its heading turned by more than `slide_turn_deg`
    /// over one slide.
    TurnedBack,
    /// One slide reached `max_slide_length`.
    SlideLimit,
    /// Under [`crate::Blend::Oriented`]: the followed field pointed against the strand's
    /// heading (dot < 0): the oriented field reverses under the strand; under
    /// [`crate::Blend::Guided`]: the oriented field is more than
    /// [`crate::TraceOptions::against_deg`] from the heading.
    AgainstField,
}

/// How many strands stopped for each [`StopReason`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct StopCounts {
    /// [`StopReason::LeftHair`].
    pub left_hair: usize,
    /// [`StopReason::EnteredBust`].
    pub entered_bust: usize,
    /// [`StopReason::SharpTurn`].
    pub sharp_turn: usize,
    /// [`StopReason::MaxLength`].
    pub max_length: usize,
    /// [`StopReason::NoField`].
    pub no_field: usize,
    /// [`StopReason::Hairline`].
    #[serde(default)]
    pub hairline: usize,
    /// [`StopReason::TurnedBack`].
    #[serde(default)]
    pub turned_back: usize,
    /// [`StopReason::SlideLimit`].
    #[serde(default)]
    pub slide_limit: usize,
    /// [`StopReason::AgainstField`].
    #[serde(default)]
    pub against_field: usize,
}

impl StopCounts {
    /// Counts one stop.
    pub fn add(&mut self, reason: StopReason) {
        match reason {
            StopReason::LeftHair => self.left_hair += 1,
            StopReason::EnteredBust => self.entered_bust += 1,
            StopReason::SharpTurn => self.sharp_turn += 1,
            StopReason::MaxLength => self.max_length += 1,
            StopReason::NoField => self.no_field += 1,
            StopReason::Hairline => self.hairline += 1,
            StopReason::TurnedBack => self.turned_back += 1,
            StopReason::SlideLimit => self.slide_limit += 1,
            StopReason::AgainstField => self.against_field += 1,
        }
    }

    /// Adds every count of `other`.
    pub fn merge(&mut self, other: &StopCounts) {
        self.left_hair += other.left_hair;
        self.entered_bust += other.entered_bust;
        self.sharp_turn += other.sharp_turn;
        self.max_length += other.max_length;
        self.no_field += other.no_field;
        self.hairline += other.hairline;
        self.turned_back += other.turned_back;
        self.slide_limit += other.slide_limit;
        self.against_field += other.against_field;
    }

    /// Sum of all counts.
    pub fn total(&self) -> usize {
        self.left_hair
            + self.entered_bust
            + self.sharp_turn
            + self.max_length
            + self.no_field
            + self.hairline
            + self.turned_back
            + self.slide_limit
            + self.against_field
    }
}

/// Which way along the oriented field a strand (or half of a gap-filled strand) is traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sense {
    /// Along `+o`: from a root toward the tip, or the tip side of a gap-filled strand.
    Downstream,
    /// Along `−o`: the scalp side of a gap-filled strand, traced from its seed toward the root.
    Upstream,
}

/// Under [`Blend::Guided`]: the oriented field leans to a side of the heading when its
/// component across the heading is longer than this (it is a unit vector).
const MIN_LEAN: f32 = 0.05;

/// The oriented field of [`Blend::Guided`] and how it steers the aligned blend.
#[derive(Clone, Copy)]
pub(crate) struct Guide<'a> {
    /// The oriented blend `m`.
    pub field: &'a dyn FieldSampler,
    /// `λ` of the sign reference `h + λ ⊥`.
    pub weight: f32,
    /// `cos` of the largest angle between `σ m` and the heading before the strand stops
    /// (`−∞`: never).
    pub cos_against: f32,
}

/// The integrator's fixed parameters.
pub(crate) struct Integrator<'a, F: ?Sized, D: ?Sized> {
    pub field: &'a F,
    /// Under [`Blend::Guided`]: the oriented field that gives `field` (an aligned blend) its
    /// sense.
    pub guide: Option<Guide<'a>>,
    pub domain: &'a D,
    /// How `field` blends (it was built with the same): under [`Blend::Oriented`] the
    /// integrator applies the half's [`Sense`] and the [`StopReason::AgainstField`] rule.
    pub blend: Blend,
    /// Step length (metres).
    pub step: f32,
    /// Longest arc length (metres).
    pub max_length: f32,
    /// `cos` of the largest turn per step.
    pub cos_max_turn: f32,
    /// Bisection steps on a boundary stop.
    pub refine: u32,
    /// `sin` of the largest exit angle that slides along Ω's boundary (0: never slide).
    pub sin_slide: f32,
    /// Depth (metres) of the outer band of Ω in which a shallow outward step is turned along
    /// the level set (0: slide on the boundary only).
    pub slide_depth: f32,
    /// `cos` of the largest turn of a sliding strand's heading over one slide (below −1: off).
    pub cos_slide_turn: f32,
    /// Longest arc length (metres) of one slide (infinite: no cap).
    pub max_slide_length: f32,
    /// Depth (metres) inward of a sliding point at which the bust means the hairline (0: off).
    pub hairline_probe: f32,
    /// Arc length (metres) without a sliding step that ends a slide.
    pub slide_gap: f32,
}

/// One slide: consecutive sliding steps (turned along the level set or slid along the boundary)
/// with gaps shorter than [`Integrator::slide_gap`].
struct Slide {
    /// Heading before the slide's first sliding step.
    start: Vec3,
    /// Arc length from the first sliding step (metres).
    length: f32,
    /// Arc length since the last sliding step (metres).
    since: f32,
}

impl<F: FieldSampler + ?Sized, D: Domain + ?Sized> Integrator<'_, F, D> {
    /// Whether `p`, at arc length `len`, may be stored. `phi` is φ(p) when already evaluated;
    /// the inside test fills it in when it reads φ (sliding on, a domain with a distance), so the
    /// next step reuses it.
    #[inline]
    fn check(
        &self,
        p: Vec3,
        len: f32,
        grace: f32,
        phi: &mut Option<f32>,
    ) -> Result<(), StopReason> {
        if self.domain.inside_bust(p) {
            Err(StopReason::EnteredBust)
        } else if len >= grace && !self.inside_hair(p, phi) {
            Err(StopReason::LeftHair)
        } else {
            Ok(())
        }
    }

    /// [`Domain::inside_hair`] at `p`, from φ(p) when known or (sliding on) read once and kept.
    #[inline]
    fn inside_hair(&self, p: Vec3, phi: &mut Option<f32>) -> bool {
        if phi.is_none() && self.sin_slide > 0.0 {
            *phi = self.domain.hair_distance(p);
        }
        match *phi {
            Some(d) => self.domain.inside_hair_at_distance(p, d),
            None => self.domain.inside_hair(p),
        }
    }

    /// Traces from `start` (not stored) with unit `heading`, appending each accepted point to
    /// `out`. `grace` is the arc length (metres) before which leaving Ω does not stop the strand;
    /// `rooted`: traced from a root toward the tip (see [`FieldCache::rooted`]); `sense`: which
    /// way along the oriented field (used under [`Blend::Oriented`]; under [`Blend::Aligned`]
    /// the heading decides). Returns the stop reason and the arc length traced.
    pub fn run(
        &self,
        start: Vec3,
        heading: Vec3,
        grace: f32,
        rooted: bool,
        sense: Sense,
        out: &mut Vec<Vec3>,
    ) -> (StopReason, f32) {
        let mut x = start;
        // φ(x) once evaluated (carried from the step that reached `x`).
        let mut phi_x: Option<f32> = None;
        let mut h = heading;
        let mut len = 0.0f32;
        let mut slide: Option<Slide> = None;
        let min_step = self.step * 1e-4;
        let mut cache = if rooted {
            FieldCache::rooted()
        } else {
            FieldCache::default()
        };
        let oriented = self.blend == Blend::Oriented;
        let mut guide_cache = if rooted {
            FieldCache::rooted()
        } else {
            FieldCache::default()
        };
        // The sign reference of the aligned blend at `p` for heading `h`: `h`, or under
        // `Guided` `h + λ ⊥`, `⊥` the side of `h` that `σ m(p)` leans to (σ: +1 downstream,
        // −1 upstream).
        let sign_sense = if sense == Sense::Upstream { -1.0 } else { 1.0 };
        // `Err(())`: the oriented field points against `h` by more than the guide allows.
        let mut reference = |p: Vec3, h: Vec3| match self.guide {
            Some(g) => match g.field.orientation_cached(p, h, &mut guide_cache) {
                Some(m) => {
                    let m = sign_sense * m;
                    let along = m.dot(h);
                    if along < g.cos_against {
                        Err(())
                    } else {
                        // The side of `h` the oriented field leans to, when it leans.
                        let across = m - along * h;
                        Ok(if across.length_squared() > MIN_LEAN * MIN_LEAN {
                            (h + g.weight * across.normalize()).normalize()
                        } else {
                            h
                        })
                    }
                }
                None => Ok(h),
            },
            None => Ok(h),
        };
        // σ: the oriented field is followed as is downstream, reversed upstream.
        let sigma = if oriented && sense == Sense::Upstream {
            -1.0
        } else {
            1.0
        };
        loop {
            let s = self.step.min(self.max_length - len);
            if s <= min_step {
                return (StopReason::MaxLength, len);
            }
            let Ok(r1) = reference(x, h) else {
                return (StopReason::AgainstField, len);
            };
            let Some(k1) = self.field.orientation_cached(x, r1, &mut cache) else {
                return (StopReason::NoField, len);
            };
            let k1 = sigma * k1;
            if oriented && k1.dot(h) < 0.0 {
                return (StopReason::AgainstField, len);
            }
            let xm = x + 0.5 * s * k1;
            let Ok(r2) = reference(xm, k1) else {
                return (StopReason::AgainstField, len);
            };
            let Some(k2) = self.field.orientation_cached(xm, r2, &mut cache) else {
                return (StopReason::NoField, len);
            };
            let k2 = sigma * k2;
            if oriented && k2.dot(h) < 0.0 {
                return (StopReason::AgainstField, len);
            }
            if k2.dot(h) < self.cos_max_turn {
                return (StopReason::SharpTurn, len);
            }
            let mut next = x + s * k2;
            let mut heading = k2;
            // φ(next) and the level-set normal at `next` once evaluated, for the inside test
            // and the slide (`normal`: `Some(n)` = computed, `n` may be `None`).
            let mut phi_next = None;
            let mut normal = None;
            // The boundary normal of this step when it slid (turned along the level set or
            // slid along the boundary).
            let mut slid: Option<Vec3> = None;
            if let Some((p, t)) =
                self.hold_depth(x, next, k2, s, &mut phi_x, &mut phi_next, &mut normal)
            {
                next = p;
                heading = t;
                slid = normal.flatten();
                phi_next = None;
                normal = None;
            }
            let mut verdict = self.check(next, len + s, grace, &mut phi_next);
            if verdict == Err(StopReason::LeftHair)
                && let Some((p, t, mut phi_p, n)) = self.slide(x, next, k2, s, normal)
                && self.check(p, len + s, grace, &mut phi_p).is_ok()
            {
                next = p;
                heading = t;
                phi_next = phi_p;
                slid = Some(n);
                verdict = Ok(());
            }
            if let Err(reason) = verdict {
                // Bisect for the farthest storable point on the segment.
                let (mut lo, mut hi) = (0.0f32, 1.0f32);
                for _ in 0..self.refine {
                    let mid = 0.5 * (lo + hi);
                    if self
                        .check(x + mid * s * k2, len + mid * s, grace, &mut None)
                        .is_ok()
                    {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if lo > 0.0 {
                    out.push(x + lo * s * k2);
                    len += lo * s;
                }
                return (reason, len);
            }
            if let Some(n) = slid {
                let run = slide.get_or_insert(Slide {
                    start: h,
                    length: 0.0,
                    since: 0.0,
                });
                run.length += s;
                run.since = 0.0;
                if let Some(reason) = self.slide_ends(next, heading, n, run) {
                    return (reason, len);
                }
            } else if let Some(run) = &mut slide {
                run.since += s;
                run.length += s;
                if run.since > self.slide_gap {
                    slide = None;
                }
            }
            out.push(next);
            len += s;
            x = next;
            phi_x = phi_next;
            h = heading;
        }
    }

    /// Inside the outer band `−slide_depth < φ`, a step that moves outward at a shallow angle
    /// (`0 < k₂·n < sin_slide`) is turned along the level set: `x + s t`,
    /// `t = normalize(k₂ − (k₂·n) n)`. `None`: not in the band, not outward, steep, or no φ.
    /// `phi_x` (φ(x)) is read only when needed and kept; `phi_next` and `normal` receive φ(next)
    /// and the normal at `next` when they were evaluated.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn hold_depth(
        &self,
        x: Vec3,
        next: Vec3,
        k2: Vec3,
        s: f32,
        phi_x: &mut Option<f32>,
        phi_next: &mut Option<f32>,
        normal: &mut Option<Option<Vec3>>,
    ) -> Option<(Vec3, Vec3)> {
        if self.sin_slide <= 0.0 || self.slide_depth <= 0.0 {
            return None;
        }
        let pn = self.domain.hair_distance(next)?;
        *phi_next = Some(pn);
        if pn <= -self.slide_depth {
            return None;
        }
        if phi_x.is_none() {
            *phi_x = self.domain.hair_distance(x);
        }
        if pn <= (*phi_x)? {
            return None;
        }
        let n = self.normal(next, s);
        *normal = Some(n);
        let n = n?;
        let e = k2.dot(n);
        if e <= 0.0 || e >= self.sin_slide {
            return None;
        }
        let t = (k2 - e * n).try_normalize()?;
        Some((x + s * t, t))
    }

    /// Whether the slide `run`, just extended by a sliding step to `p` with heading `t` along
    /// the boundary of outward normal `n`, ends the strand (before `p` is stored): the bust lies
    /// `hairline_probe` inward of `p` (Ω is that thin there: the hairline), the heading turned
    /// back from the slide's first one, or the slide is `max_slide_length` long.
    #[inline]
    fn slide_ends(&self, p: Vec3, t: Vec3, n: Vec3, run: &Slide) -> Option<StopReason> {
        if self.hairline_probe > 0.0 && self.domain.inside_bust(p - self.hairline_probe * n) {
            Some(StopReason::Hairline)
        } else if t.dot(run.start) < self.cos_slide_turn {
            Some(StopReason::TurnedBack)
        } else if run.length > self.max_slide_length {
            Some(StopReason::SlideLimit)
        } else {
            None
        }
    }

    /// Outward unit normal of Ω's level set at `p`: `∇φ / |∇φ|` by central differences of
    /// spacing `s / 4`.
    fn normal(&self, p: Vec3, s: f32) -> Option<Vec3> {
        let h = 0.25 * s;
        let phi = |q: Vec3| self.domain.hair_distance(q);
        let d = |e: Vec3| Some(phi(p + e * h)? - phi(p - e * h)?);
        Vec3::new(d(Vec3::X)?, d(Vec3::Y)?, d(Vec3::Z)?).try_normalize()
    }

    /// The sliding step from `x` (inside) whose plain step `x + s k2 = next` left Ω: the point
    /// along the boundary, the new heading and φ at that point when it was read (no pull-back),
    /// or `None` for a steep exit or a domain without a signed distance (see the module docs).
    /// `normal`: the normal at `next` when already evaluated.
    fn slide(
        &self,
        x: Vec3,
        next: Vec3,
        k2: Vec3,
        s: f32,
        normal: Option<Option<Vec3>>,
    ) -> Option<(Vec3, Vec3, Option<f32>, Vec3)> {
        if self.sin_slide <= 0.0 {
            return None;
        }
        let phi = |p: Vec3| self.domain.hair_distance(p);
        let n = normal.unwrap_or_else(|| self.normal(next, s))?;
        let e = k2.dot(n);
        if e >= self.sin_slide {
            return None;
        }
        let t = (k2 - e * n).try_normalize()?;
        let mut p = x + s * t;
        let d = phi(p)?;
        let mut phi_p = Some(d);
        if d >= 0.0 {
            let n = self.normal(p, s).unwrap_or(n);
            p -= (d + 0.02 * s) * n;
            phi_p = None;
        }
        let step = p - x;
        let t = step.try_normalize()?;
        // The pull-back must not turn the step into a different one.
        (step.length() > 0.5 * s && t.dot(k2) > 0.0).then_some((p, t, phi_p, n))
    }
}
