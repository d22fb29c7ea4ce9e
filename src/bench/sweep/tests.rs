//! Parsing a sweep's parameters: shorthand, types and misspelt fields.

use super::*;

#[test]
fn params_parse_with_shorthand_and_types() {
    let p = parse_param("lanes=1,2,4").expect("valid");
    assert_eq!(p.path, "timing.lanes");
    assert_eq!(p.values, vec![json!(1), json!(2), json!(4)]);
    let f = parse_param("functional.formats.normal=s1.12,s1.16").expect("valid");
    assert!(f.functional());
    assert_eq!(f.values[0], json!("s1.12"));
    assert!(parse_param("lanes").is_err());
    assert_eq!(
        parse_param("fifos.pixel=2").expect("ok").path,
        "timing.fifos.pixel"
    );
    assert_eq!(
        parse_param("znorm.target_lsb=0.5").expect("ok").path,
        "functional.znorm.target_lsb"
    );
    assert!(parse_param("a..b=1").is_err());
}

#[test]
fn a_misspelt_field_is_refused_by_name() {
    let base: Value =
        serde_json::from_str(include_str!("../../../hw/baseline.json")).expect("json");
    let (scene, _) = crate::scene::file::resolve("cube").expect("built in");
    let plan = SweepPlan::single(
        base,
        "hw/baseline.json".into(),
        "cube".into(),
        scene,
        ShadeConfig::default(),
        vec![parse_param("timing.lanez=1,2").expect("syntax")],
    );
    let e = grid(&plan).err().expect("refused").to_string();
    assert!(e.contains("lanez"), "{e}");
}
