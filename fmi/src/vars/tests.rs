//! Tests of the variable table: look-ups, the builder, dependencies, access.
use super::*;

fn table(vrs: &[u32]) -> VariableTable {
    VariableTable::new(
        vrs.iter().map(|&vr| Variable::real_output(format!("y{vr}"), None, "an output").with_vr(vr)).collect(),
    )
}

#[test]
fn by_vr_finds_dense_and_sparse_value_references() {
    // dense (direct index, with holes) and sparse (binary search) tables agree
    for vrs in [&[3u32, 0, 1, 5][..], &[7, 1_000_000, 42]] {
        let t = table(vrs);
        for &vr in vrs {
            assert_eq!(t.by_vr(vr).unwrap().name, format!("y{vr}"));
        }
        for vr in [2, 4, 6, 8, 999_999, u32::MAX] {
            assert!(t.by_vr(vr).is_none(), "{vr}");
            assert_eq!(t.access(vr), Access::NONE, "{vr}");
        }
    }
    assert!(table(&[]).by_vr(0).is_none());
}

#[test]
fn a_builder_numbers_the_variables_by_position() {
    let mut b = TableBuilder::new();
    b.push('u', Variable::real_input("u", 0.0, None, "an input"))
        .push('y', Variable::real_output("y", None, "an output").with_vr(7));
    b.push('n', Variable::integer_output("n", "a count"));
    let entries = b.into_entries();
    let got: Vec<(char, &str, u32)> = entries.iter().map(|(s, v)| (*s, v.name.as_str(), v.vr)).collect();
    assert_eq!(got, [('u', "u", 0), ('y', "y", 1), ('n', "n", 2)]);
}

#[test]
fn dependencies_are_declared_by_slot_and_checked() {
    let mut b = TableBuilder::new();
    b.push('y', Variable::real_output("y", None, "an output"));
    b.push('u', Variable::real_input("u", 0.0, None, "an input"));
    b.push('p', Variable::real_parameter("p", 1.0, None, "a parameter"));
    b.push('z', Variable::real_output("z", None, "an output"));
    b.declare_dependencies(|s| (*s == 'y').then(|| (vec!['u'], vec!['p', 'u'])));
    let vars: Vec<Variable> = b.into_entries().into_iter().map(|(_, v)| v).collect();
    assert_eq!((vars[0].dependencies.clone(), vars[0].initial_dependencies.clone()), (Some(vec![1]), Some(vec![2, 1])));
    assert_eq!((vars[3].dependencies.clone(), vars[3].initial_dependencies.clone()), (None, None));
    assert!(VariableTable::check(&vars).is_ok());
    let refused = |f: fn(&mut Vec<Variable>)| {
        let mut v = vars.clone();
        f(&mut v);
        VariableTable::check(&v).unwrap_err()
    };
    assert!(refused(|v| v[0].dependencies = Some(vec![2])).contains("not an input"), "a parameter at a step");
    assert!(refused(|v| v[0].dependencies = Some(vec![1, 1])).contains("twice"));
    assert!(refused(|v| v[0].initial_dependencies = Some(vec![3])).contains("not a known"), "an output");
    assert!(refused(|v| v[0].dependencies = Some(vec![9])).contains("no variable"));
    assert!(refused(|v| v[1].dependencies = Some(vec![])).contains("not an unknown"), "an input");
}

#[test]
#[should_panic(expected = "not in the table")]
fn a_dependency_on_a_missing_slot_is_a_programming_error() {
    let mut b = TableBuilder::new();
    b.push('y', Variable::real_output("y", None, "an output"));
    b.declare_dependencies(|_| Some((vec!['u'], vec![])));
}

#[test]
fn access_is_the_type_and_the_settability() {
    let t = VariableTable::new(vec![
        Variable::real_input("u", 0.0, None, "an input"),
        Variable::real_parameter("p", 1.0, None, "a fixed parameter").with_vr(1),
        Variable::integer_parameter("n", 1, "a fixed parameter").tunable().with_vr(2),
        Variable::real_output("y", None, "an output").with_vr(3),
    ]);
    let (real, int) = (VarType::Real, VarType::Integer);
    for (vr, read, before, step) in
        [(0, real, true, true), (1, real, true, false), (2, int, true, true), (3, real, false, false)]
    {
        let a = t.access(vr);
        assert!(a.allows(Access::read(read)) && !a.allows(Access::read(VarType::Boolean)), "{vr}");
        assert_eq!(a.allows(Access::write(read, false)), before, "{vr}");
        assert_eq!(a.allows(Access::write(read, true)), step, "{vr}");
        assert_eq!(a, Access::of(t.by_vr(vr).unwrap()));
    }
    assert!(!t.access(0).allows(Access::write(int, false)), "the type is part of the access");
}

#[test]
fn derivatives_are_declared_by_slot_and_their_states_are_knowns() {
    let mut b = TableBuilder::new();
    b.push('x', Variable::real_output("x", None, "a state"));
    b.push('v', Variable::real_local("v", None, "its derivative"));
    b.push('u', Variable::real_input("u", 0.0, None, "an input"));
    b.push('y', Variable::real_output("y", None, "an output of the state"));
    b.declare_dependencies(|s| match s {
        'x' => Some((vec!['x'], vec![])),
        'v' => Some((vec!['x', 'u'], vec![])),
        'y' => Some((vec!['x'], vec![])),
        _ => None,
    });
    b.declare_derivatives(|s| (*s == 'v').then_some('x'));
    let vars: Vec<Variable> = b.into_entries().into_iter().map(|(_, v)| v).collect();
    assert!(VariableTable::check(&vars).is_ok(), "{:?}", VariableTable::check(&vars));
    let t = VariableTable::new(vars.clone());
    assert_eq!(t.derivatives(), [(1, 0)]);
    assert!(t.is_initial_unknown(&vars[1]), "a calculated derivative is an initial unknown");
    let refused = |f: fn(&mut Vec<Variable>)| {
        let mut v = vars.clone();
        f(&mut v);
        VariableTable::check(&v).unwrap_err()
    };
    assert!(refused(|v| v[3].dependencies = Some(vec![3])).contains("not an input or a continuous state"));
    assert!(refused(|v| v[1].derivative = Some(9)).contains("not another Real"));
    assert!(refused(|v| v[3].derivative = Some(0)).contains("a second derivative"));
}
