//! The arguments' tests: value enums, bare isdlab.

use super::*;
use isdlab::model::maneuver::ManeuverKind;

#[test]
fn the_value_enums_name_what_the_library_takes() {
    use isdlab::model::road::{RoadClass as Class, RoadFrame as Frame};
    // Every library manoeuvre has its value, under its own name.
    for kind in ManeuverKind::ALL {
        let m = Maneuver::from_str(kind.name(), false).expect("a value per manoeuvre");
        assert_eq!(m.kind(), kind);
    }
    assert_eq!(Maneuver::value_variants().len(), ManeuverKind::ALL.len());
    // Each road class's value is its library class's letter ("none": a
    // flat road), every class has one; each frame's value its name.
    for c in RoadClass::value_variants() {
        let value = c.to_possible_value().expect("named");
        match c.class() {
            Some(k) => assert_eq!(value.get_name(), k.letter().to_string()),
            None => assert_eq!(value.get_name(), "none"),
        }
    }
    assert_eq!(RoadClass::value_variants().len(), Class::ALL.len() + 1);
    for f in RoadFrame::value_variants() {
        let value = f.to_possible_value().expect("named");
        assert_eq!(
            Frame::from_name(value.get_name()).expect("a frame"),
            f.frame()
        );
    }
    for b in BackendName::value_variants() {
        assert_eq!(b.to_possible_value().expect("named").get_name(), b.name());
        let kind = isdlab::engine::open::BackendKind::parse(b.name()).expect("a backend");
        assert_eq!((b.kind(), BackendName::of(kind)), (kind, *b));
    }
}

#[test]
fn bare_isdlab_is_simulate_on_the_same_definitions() {
    let Command::Simulate(a) = Cli::bare() else {
        panic!("bare isdlab is not simulate");
    };
    assert_eq!(a.run.backend(), BackendName::Cpu);
    let mc = a
        .run
        .monte_carlo(0)
        .ok()
        .expect("the default Monte Carlo set");
    assert_eq!((a.every, mc.roads, mc.perturb_seed), (1, 1, 1));
}
