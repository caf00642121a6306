//! The reference agent on the whole suite, and the ideal observer beside other agents.

use infoseeker::agent::{AgentConfig, AgentKind, EpisodeSpec, run_episode};
use infoseeker::bayes::observer::for_task;
use infoseeker::env::{Env, INSTANCES, TaskId};
use infoseeker::trace::{Event, StopReason};

#[tokio::test]
async fn bayes_solves_every_instance_within_budget() {
    for task in TaskId::ALL {
        let mut steps = 0u32;
        for i in 0..INSTANCES {
            let r = run_episode(EpisodeSpec::new(task, i, AgentKind::Bayes))
                .await
                .unwrap();
            assert!(r.summary.success, "{task} {i}: {:?}", r.summary.stop);
            assert!(r.summary.steps <= 100);
            steps += r.summary.steps;
        }
        println!(
            "{task}: mean {:.2} steps",
            f64::from(steps) / INSTANCES as f64
        );
    }
}

#[tokio::test]
async fn observer_reports_beside_a_scripted_agent_and_attributes_failure() {
    // A scripted agent that only looks: the observer learns nothing decisive on arm/perturbed.
    let task = TaskId::ArmPerturbed;
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Scripted);
    spec.config = AgentConfig {
        script: vec!["Check".into(), "Help".into()],
        ..AgentConfig::default()
    };
    spec.observer = for_task(task, 0);
    let r = run_episode(spec).await.unwrap();
    assert_eq!(r.summary.stop, StopReason::AgentEnded);
    assert_eq!(r.summary.failure.as_deref(), Some("information-seeking"));
    assert_eq!(r.summary.bits_per_step, Some(0.0));
    assert_eq!(
        r.events
            .iter()
            .filter(|e| matches!(e, Event::Belief { .. }))
            .count(),
        2
    );

    // Moving and checking pins the offset: the information was there; failure is downstream.
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Scripted);
    spec.config = AgentConfig {
        script: vec!["Move 2.0 0.0".into(), "Check".into()],
        ..AgentConfig::default()
    };
    spec.observer = for_task(task, 0);
    let r = run_episode(spec).await.unwrap();
    if !r.summary.success {
        assert_eq!(r.summary.failure.as_deref(), Some("downstream"));
    }
    let bits: Vec<f64> = r
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Belief {
                bits_learned,
                hypotheses,
                ..
            } => Some((*bits_learned, *hypotheses)),
            _ => None,
        })
        .map(|(b, _)| b)
        .collect();
    assert!(
        (bits.iter().sum::<f64>() - 121f64.log2()).abs() < 1e-9,
        "all of log2(121) bits learned: {bits:?}"
    );
    assert!(Env::open(task, 0).is_ok());
}
