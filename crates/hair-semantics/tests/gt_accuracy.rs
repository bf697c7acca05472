mod common;
use common::{fixture_case, point_polyline};
#[test]
fn explore() {
    let c = fixture_case("bob");
    let out = c.run();
    eprintln!("{:#?}", out.diagnostics);
    let gt = c.gt_parting.as_ref().unwrap();
    eprintln!("gt ends {} {} ; visible {}", gt[0], gt[gt.len()-1], c.visible_parting.len());
    for p in &out.partings { eprintln!("fitted ends {} {} n {}", p.scalp[0], p.scalp[p.scalp.len()-1], p.scalp.len()); }
    for q in &c.visible_parting {
        let d = out.partings.iter().map(|p| point_polyline(*q, &p.scalp)).fold(f32::INFINITY, f32::min);
        if d > 0.006 { eprintln!("visible {q} d {d:.4}"); }
    }
}
