//! The instance suite as a whole: every instance of every configuration is pinned by its
//! fingerprint, is solvable within the budget, and in perturbed configurations the
//! perturbation matters. Regenerate the pins (after bumping SUITE) with
//! `INFOSEEKER_WRITE_FINGERPRINTS=1 cargo test --test suite`.

use infoseeker::env::{self, Env, INSTANCES, TaskId, fingerprint};
use std::collections::BTreeMap;

const PINS: &str = "tests/data/fingerprints-v1.txt";

fn all_fingerprints() -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for task in TaskId::ALL {
        for i in 0..INSTANCES {
            let env = Env::open(task, i).unwrap();
            out.insert(format!("{task} {i:02}"), fingerprint(&env));
        }
    }
    out
}

#[test]
fn fingerprints_of_all_550_instances_are_pinned() {
    let now = all_fingerprints();
    assert_eq!(now.len(), 550);
    let text: String = now.iter().map(|(k, v)| format!("{k} {v}\n")).collect();
    if std::env::var_os("INFOSEEKER_WRITE_FINGERPRINTS").is_some() {
        std::fs::write(PINS, &text).unwrap();
    }
    let pinned = std::fs::read_to_string(PINS).expect("the pinned fingerprints file");
    for (line_now, line_pinned) in text.lines().zip(pinned.lines()) {
        assert_eq!(
            line_now, line_pinned,
            "instance changed: bump env::SUITE and re-pin"
        );
    }
    assert_eq!(text.lines().count(), pinned.lines().count());
}

#[test]
fn every_instance_is_solvable_and_perturbations_matter() {
    for task in TaskId::ALL {
        for i in 0..INSTANCES {
            let env = Env::open(task, i).unwrap();
            let plan = env
                .solve()
                .unwrap_or_else(|| panic!("{task} {i} has no solution"));
            assert!(plan.len() <= 60, "{task} {i}: plan of {} steps", plan.len());
            assert!(env::plan_succeeds(&mut env.clone(), &plan), "{task} {i}");
            if task.is_perturbed() {
                let naive = env::solve(task, &env.unperturbed_instance());
                let fails = match naive {
                    None => true,
                    Some(p) => !env::plan_succeeds(&mut env.clone(), &p),
                };
                assert!(fails, "{task} {i}: the perturbation does not matter");
            }
        }
    }
}

#[test]
fn generation_is_deterministic_and_indices_are_checked() {
    for task in TaskId::ALL {
        assert_eq!(
            env::instance(task, 7).unwrap(),
            env::instance(task, 7).unwrap()
        );
        assert!(env::instance(task, INSTANCES).is_err());
    }
    assert!("arm/unknown".parse::<TaskId>().is_err());
}

#[test]
fn domain_descriptions_are_shared_within_a_family() {
    for task in TaskId::ALL {
        for other in TaskId::ALL
            .into_iter()
            .filter(|o| o.family() == task.family())
        {
            assert_eq!(
                Env::open(task, 0).unwrap().domain(),
                Env::open(other, 3).unwrap().domain()
            );
        }
    }
}
