//! Strokes drawn as view rays: a feature's editing stroke placed on the kept surface (paper
//! 4.1, the rays onto the scaffold's strip) and a cross-section drawn across a feature.

use super::*;

impl Streamlines {
    /// An editing stroke from view rays: the first and last rays that hit the region give the
    /// end points, the others are projected onto the scaffold between them (extruded in the view
    /// plane). Returns the 3D stroke (targets) for a [`FeatureSpec`]. The rays meet the kept
    /// surface: while a feature preview is on display (e.g. of this very one), the one before it.
    pub fn stroke_from_rays(
        &self,
        rays: &[(DVec3, DVec3)],
        template: &FeatureSpec,
    ) -> Result<Vec<[f64; 3]>, EditError> {
        let e = self.edited.as_ref().ok_or(EditError::NoRegion)?;
        let (mesh, u, v) = match &self.kept_surface {
            Some(k) => (&k.region_mesh, &k.u, &k.v),
            None => (&e.region_mesh, &e.u, &e.v),
        };
        // The design's locator and face tree serve while features have not refined the region
        // (they depend on the faces and the (u,v), and the tree's boxes grow by how far the
        // features moved the vertices).
        let own;
        let surface = match &self.design {
            Some(d) if d.mesh().faces() == mesh.faces() && d.u == *u && d.v == *v => {
                let moved = d
                    .mesh()
                    .positions()
                    .iter()
                    .zip(mesh.positions())
                    .map(|(a, b)| DVec3::from_array(*a).distance(DVec3::from_array(*b)))
                    .fold(0.0, f64::max);
                Surface::on_design(mesh, d, moved)
            }
            _ => {
                own = UvLocator::new(mesh, u, v);
                Surface::new(mesh, u, v, &own)
            }
        };
        rays_onto_scaffold(&surface, rays, template, self.features.len())
    }

    /// [`Streamlines::section_from_rays`] for feature `i` (its `resolved` box as the section
    /// began): e.g. a mirrored section for the feature's mirror image.
    pub fn section_for(
        &self,
        i: usize,
        rays: &[(DVec3, DVec3)],
        resolved: &Resolved,
    ) -> Result<FeatureSpec, EditError> {
        let d = self.design.as_ref().ok_or(EditError::NoRegion)?;
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        self.section_on(&surface, i, resolved, rays)
    }

    pub(super) fn section_on(
        &self,
        surface: &Surface<'_>,
        i: usize,
        target: &Resolved,
        rays: &[(DVec3, DVec3)],
    ) -> Result<FeatureSpec, EditError> {
        let mut f = self.features.get(i).ok_or(EditError::NoFeature(i))?.clone();
        let mut template = f.clone();
        template.family = FamilyChoice::Fixed(target.family.other());
        let stroke = rays_onto_scaffold(surface, rays, &template, i)?;
        let (profile, grow) =
            streamform_solver::feature::section_profile(surface, target, &stroke, i)?;
        let width = match f.width {
            Some(w) => w,
            None => {
                let [a, b] =
                    [0, f.stroke.len().saturating_sub(1)].map(|k| DVec3::from_array(f.stroke[k]));
                Scaffold::new(surface, [a, b], f.family, f.direction, i)?.chord
                    * feature::DEFAULT_WIDTH
            }
        };
        f.across = profile;
        f.width = Some(width * grow);
        Ok(f)
    }

    /// A cross-section drawn across a feature (view rays, drawn as an editing stroke is: from
    /// the surface on one side of the feature, over it, to the surface on the other side):
    /// which feature it crosses (the last enabled one it fits, see
    /// [`streamform_solver::feature::section_profile`]) and that feature with the section as its
    /// across profile and its width changed so that it spans the section. The section is
    /// measured on the design's surface (without features), so it gives the feature's whole
    /// silhouette. `resolved`: the enabled features as resolved when the section began (the
    /// kept edited mesh's, not a preview's: [`Streamlines::edited`] then).
    pub fn section_from_rays(
        &self,
        rays: &[(DVec3, DVec3)],
        resolved: &[Resolved],
    ) -> Result<(usize, FeatureSpec), EditError> {
        let Some(d) = &self.design else {
            return Err(EditError::NoRegion);
        };
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        let mut first_error = None;
        let enabled = (0..self.features.len())
            .rev()
            .filter_map(|i| Some((i, resolved.get(self.enabled_rank(i)?)?)));
        for (i, target) in enabled {
            match self.section_on(&surface, i, target, rays) {
                Ok(f) => return Ok((i, f)),
                Err(err) => {
                    first_error.get_or_insert(err);
                }
            }
        }
        Err(match first_error {
            // No ray hit the surface (or only one did).
            Some(EditError::Feature(FeatureError::TooShort(_))) => EditError::Setting(
                "start the cross-section on the surface beside a feature and end it on the \
                 surface on its other side"
                    .into(),
            ),
            Some(e) => e,
            None if self.features.is_empty() => EditError::Setting(
                "draw a feature first; a cross-section is drawn across one".into(),
            ),
            None => EditError::Setting(
                "every feature is off; turn one on to draw its cross-section".into(),
            ),
        })
    }

    /// Whether feature `b`, the mirror image of feature `a` (`reflect` maps a point to its
    /// image), runs across the other way: its across coordinate grows where the image of `a`'s
    /// falls, so that what is copied from `a` to `b` across the streamlines (a drawn profile, an
    /// across offset) must be mirrored (t -> -t) to keep the pair symmetric. Measured on the
    /// design at the middle of `a`'s source curve and at its image; with the two features'
    /// source families. `None` without a design, or when either feature does not resolve there.
    pub fn mirror_reverses_across(
        &self,
        a: &FeatureSpec,
        b: &FeatureSpec,
        reflect: &dyn Fn(DVec3) -> DVec3,
    ) -> Option<(bool, Family, Family)> {
        let d = self.design.as_ref()?;
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        let (ra, rb) = (
            feature::resolve(&surface, a, 0).ok()?,
            feature::resolve(&surface, b, 1).ok()?,
        );
        let across = |family: Family, p: DVec3| -> Option<DVec3> {
            let hit = d.index().bvh.closest(d.mesh(), p)?;
            let values = if feature::coords(family, 0, 1).0 == 0 {
                &d.u
            } else {
                &d.v
            };
            let g = streamform_solver::fem::face_gradient(d.mesh(), hit.face as usize, values);
            g.is_finite().then_some(g)
        };
        let pa = DVec3::from_array(*ra.source.get(ra.source.len() / 2)?);
        let ga = across(ra.family, pa)?;
        let gb = across(rb.family, reflect(pa))?;
        // The image of a's gradient (the reflection's linear part).
        let image = reflect(pa + ga) - reflect(pa);
        Some((gb.dot(image) < 0.0, ra.family, rb.family))
    }
}

/// The first and last rays that hit the surface give a stroke's end points, the others are
/// projected onto the scaffold between them (extruded in the view plane); `index` numbers the
/// feature in messages.
pub(super) fn rays_onto_scaffold(
    surface: &Surface<'_>,
    rays: &[(DVec3, DVec3)],
    template: &FeatureSpec,
    index: usize,
) -> Result<Vec<[f64; 3]>, EditError> {
    // The first and the last ray that hit the region (cast from each end inwards: the rays
    // in between are not cast at all).
    let hit = |k: usize| {
        let (o, d) = rays[k];
        surface.ray(o, d).map(|h| (k, h.1))
    };
    let first = (0..rays.len()).find_map(hit);
    let last = first.and_then(|(a, pa)| (a + 1..rays.len()).rev().find_map(hit).or(Some((a, pa))));
    let (Some((a, pa)), Some((b, pb))) = (first, last) else {
        return Err(FeatureError::TooShort(index).into());
    };
    // One ray that hits is not a stroke.
    if b <= a {
        return Err(FeatureError::TooShort(index).into());
    }
    let sc = Scaffold::new(
        surface,
        [pa, pb],
        template.family,
        template.direction,
        index,
    )?;
    let view = rays[a].1;
    if sc.edge_on(view) {
        return Err(FeatureError::EdgeOn.into());
    }
    // The end rays are projected onto the strip too, like the others: the surface points
    // they hit lie a little across the source streamline (it runs through the mean of the
    // ends' values), which seen from the side is a height; taking them from the strip keeps
    // the ends consistent with their neighbours, and the end-offset removal then flattens it.
    // A strip crossing far from the surface point (a ray grazing a curved strip) is not used.
    let near = 0.02 * surface.diagonal();
    let end = |ray: &(DVec3, DVec3), hit: DVec3| -> [f64; 3] {
        sc.ray_hits(ray.0, ray.1)
            .into_iter()
            .map(|h| h.3)
            .filter(|t| (*t - hit).length() <= near)
            .min_by(|x, y| (*x - hit).length().total_cmp(&(*y - hit).length()))
            .unwrap_or(hit)
            .to_array()
    };
    let mut out = vec![end(&rays[a], pa)];
    out.extend(
        sc.project_rays(&rays[a + 1..b])
            .iter()
            .map(|h| h.2.to_array()),
    );
    out.push(end(&rays[b], pb));
    Ok(out)
}
