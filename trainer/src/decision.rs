//! Why a frame is in or out of a skill, as one value set where the pipeline decides it.
//!
//! Training takes a position on every candidate frame of every skill in stages, always in
//! this order ([`Decision::stage`]):
//!
//! 1. link analysis (`links`: co-motion or precision, or a link persisting through a hold);
//! 2. the human's link override (`annotations.toml`: forced or suppressed);
//! 3. ω selection (`select`; every unlinked frame for methods without selection);
//! 4. the human's frame override (pinned or excluded);
//! 5. the fallback when nothing is selected (the most precise unlinked candidate);
//! 6. the stale passes (`stale`: snapshot, relays, follows).
//!
//! Each stage that takes a position leaves a verdict. The frame's [`Decision`] is the verdict
//! that set its final state: the first verdict, replaced by each later one that changes the
//! state ([`Outcome`]). Verdicts that a later stage overruled, or that agreed with the state
//! already in force, stay as the decision's history, in stage order. So a frame excluded by a
//! human whose ω was below τ_ω anyway is `Dropped(BelowTau)` with `Excluded` in its history,
//! and a pinned frame with a low ω is `Selected(Pinned)` with `BelowTau` in its history.
//!
//! Before this type the answer was spread over six booleans and options of the report, and
//! five front ends derived a label from them, each a little differently. Every front end now
//! prints a decision through its one [`Display`](std::fmt::Display).

use std::fmt;

use serde::{Deserialize, Serialize};

/// A frame's decision in one skill, or one stage's verdict in its history. Serialised with a
/// `kind` (`selected`, `linked`, `dropped`, `unlinked`) and the fields of its cause.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Decision {
    /// The policy fuses this frame's stream.
    Selected(Selected),
    /// The frame moves with the end-effector: not a candidate.
    Linked(Linked),
    /// A candidate the policy does not use.
    Dropped(Dropped),
    /// A human suppressed the link: the frame went on to selection. Never a final decision
    /// (selection always follows), only history.
    Unlinked,
}

/// Why a frame is selected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum Selected {
    /// ω above τ_ω (paper eq. 6).
    #[serde(rename = "omega")]
    ByOmega {
        /// The frame's ω.
        omega: f64,
        /// The threshold τ_ω.
        tau: f64,
    },
    /// A human pinned it.
    Pinned,
    /// Nothing else was selected: every skill follows at least its most precise unlinked
    /// candidate.
    Fallback {
        /// The frame's ω.
        omega: f64,
    },
    /// The method has no selection: every unlinked frame is used.
    Unfiltered,
}

/// Why a frame is linked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum Linked {
    /// Link analysis under the configured rule.
    Analysis,
    /// Linked in the previous skill, and the jaws stayed closed on a rigid grasp.
    Persisted,
    /// A human forced the link.
    Human,
}

/// Why a candidate is not used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum Dropped {
    /// ω not above τ_ω.
    BelowTau {
        /// The frame's ω.
        omega: f64,
        /// The threshold τ_ω.
        tau: f64,
    },
    /// A human excluded it.
    Excluded,
    /// Selected, then dropped by a stale pass (see `stale`).
    Stale(Stale),
}

/// Which stale rule dropped another arm's frame (see `stale`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum Stale {
    /// That arm follows only its own virtual frames where this skill ends: a snapshot of the
    /// scene (`stale::deselect`).
    Snapshot,
    /// That arm reaches for `object` here, which this skill follows itself
    /// (`stale::deselect_derived`).
    Relays {
        /// The object it relays.
        object: String,
    },
    /// The arm moving this frame follows `frame` of this arm here, on its way to a later goal
    /// (`stale::deselect_followers`).
    Follows {
        /// What of this arm it follows: its carried object or `<arm>_ee`.
        frame: String,
    },
}

/// The state a verdict leaves a frame in; a verdict decides when it changes the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Used by the policy.
    Selected,
    /// Not a candidate.
    Linked,
    /// Not used.
    Dropped,
    /// A candidate for selection, not yet decided.
    Candidate,
}

impl Decision {
    /// The state this verdict leaves the frame in.
    pub fn outcome(&self) -> Outcome {
        match self {
            Decision::Selected(_) => Outcome::Selected,
            Decision::Linked(_) => Outcome::Linked,
            Decision::Dropped(_) => Outcome::Dropped,
            Decision::Unlinked => Outcome::Candidate,
        }
    }

    /// The pipeline stage that gives this verdict (see the module docs), 1-based.
    pub fn stage(&self) -> u8 {
        match self {
            Decision::Linked(Linked::Analysis | Linked::Persisted) => 1,
            Decision::Linked(Linked::Human) | Decision::Unlinked => 2,
            Decision::Selected(Selected::ByOmega { .. } | Selected::Unfiltered)
            | Decision::Dropped(Dropped::BelowTau { .. }) => 3,
            Decision::Selected(Selected::Pinned) | Decision::Dropped(Dropped::Excluded) => 4,
            Decision::Selected(Selected::Fallback { .. }) => 5,
            Decision::Dropped(Dropped::Stale(_)) => 6,
        }
    }

    /// Whether a human gave this verdict.
    pub fn by_human(&self) -> bool {
        matches!(
            self,
            Decision::Linked(Linked::Human)
                | Decision::Unlinked
                | Decision::Selected(Selected::Pinned)
                | Decision::Dropped(Dropped::Excluded)
        )
    }

    /// Whether ω against τ_ω alone made this verdict (a front end that shows ω need not
    /// say more).
    pub fn by_omega(&self) -> bool {
        matches!(
            self,
            Decision::Selected(Selected::ByOmega { .. })
                | Decision::Dropped(Dropped::BelowTau { .. })
        )
    }

    /// The stale rule, when a stale pass dropped the frame.
    pub fn stale(&self) -> Option<&Stale> {
        match self {
            Decision::Dropped(Dropped::Stale(s)) => Some(s),
            _ => None,
        }
    }
}

/// A decision with its history, built stage by stage (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Ruling {
    /// The verdict that set the frame's state.
    pub decision: Decision,
    /// The other verdicts, in stage order.
    pub history: Vec<Decision>,
}

impl Ruling {
    /// A ruling from a first verdict.
    pub fn new(first: Decision) -> Self {
        Ruling {
            decision: first,
            history: Vec::new(),
        }
    }

    /// A later stage's verdict: it becomes the decision when it changes the frame's state,
    /// else it joins the history.
    pub fn decide(&mut self, verdict: Decision) {
        if verdict.outcome() == self.decision.outcome() {
            self.note(verdict);
        } else {
            let old = std::mem::replace(&mut self.decision, verdict);
            self.note(old);
        }
    }

    /// A verdict that applied but cannot change the state (a linked frame a human also
    /// excluded): history only, in stage order.
    pub fn note(&mut self, verdict: Decision) {
        let at = self
            .history
            .partition_point(|h| h.stage() <= verdict.stage());
        self.history.insert(at, verdict);
    }

    /// [`Ruling::decide`] for `verdict` when there is a ruling, else a new one.
    pub fn then(ruling: Option<Ruling>, verdict: Decision) -> Ruling {
        match ruling {
            Some(mut r) => {
                r.decide(verdict);
                r
            }
            None => Ruling::new(verdict),
        }
    }
}

/// `{}`: the decision as a sentence (the studio, the summary); `{:#}`: as a short tag (the
/// table, the figures' bar labels, the ω chart).
impl fmt::Display for Decision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let short = f.alternate();
        match self {
            Decision::Selected(s) => match s {
                Selected::ByOmega { omega, tau } if short => {
                    write!(f, "selected (ω {omega:.2} > {tau})")
                }
                Selected::ByOmega { omega, tau } => {
                    write!(f, "selected: ω {omega:.2} is above τ_ω {tau}")
                }
                Selected::Pinned if short => write!(f, "pinned"),
                Selected::Pinned => write!(f, "selected: pinned by a human"),
                Selected::Fallback { .. } if short => write!(f, "fallback"),
                Selected::Fallback { omega } => write!(
                    f,
                    "selected: nothing else was, and it is the most precise candidate (ω {omega:.2})"
                ),
                Selected::Unfiltered if short => write!(f, "selected"),
                Selected::Unfiltered => {
                    write!(f, "selected: this method uses every unlinked frame")
                }
            },
            Decision::Linked(l) => match (l, short) {
                (Linked::Analysis, true) => write!(f, "linked"),
                (Linked::Analysis, false) => {
                    write!(f, "linked: moves with the end-effector, not a candidate")
                }
                (Linked::Persisted, true) => write!(f, "linked (held)"),
                (Linked::Persisted, false) => write!(
                    f,
                    "linked: held from the previous skill (jaws closed, grasp rigid)"
                ),
                (Linked::Human, true) => write!(f, "linked (human)"),
                (Linked::Human, false) => write!(f, "linked: forced by a human"),
            },
            Decision::Dropped(d) => match d {
                Dropped::BelowTau { omega, tau } if short => {
                    write!(f, "dropped (ω {omega:.2} ≤ {tau})")
                }
                Dropped::BelowTau { omega, tau } => {
                    write!(f, "dropped: ω {omega:.2} is not above τ_ω {tau}")
                }
                Dropped::Excluded if short => write!(f, "excluded"),
                Dropped::Excluded => write!(f, "dropped: excluded by a human"),
                Dropped::Stale(s) => match (s, short) {
                    (Stale::Snapshot, true) => write!(f, "stale"),
                    (Stale::Snapshot, false) => write!(
                        f,
                        "dropped as stale: that arm follows only its own virtual frames here"
                    ),
                    (Stale::Relays { object }, true) => write!(f, "stale (relays {object})"),
                    (Stale::Relays { object }, false) => write!(
                        f,
                        "dropped as stale: that arm reaches for {object} here, which this skill follows itself"
                    ),
                    (Stale::Follows { frame }, true) => write!(f, "stale (follows {frame})"),
                    (Stale::Follows { frame }, false) => write!(
                        f,
                        "dropped as stale: the arm moving it follows {frame} here, on its way to a later goal"
                    ),
                },
            },
            Decision::Unlinked if short => write!(f, "unlinked (human)"),
            Decision::Unlinked => write!(f, "link suppressed by a human"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn below() -> Decision {
        Decision::Dropped(Dropped::BelowTau {
            omega: 0.05,
            tau: 0.1,
        })
    }

    #[test]
    fn serialised_with_a_kind_and_its_fields_and_read_back() {
        let all = [
            Decision::Selected(Selected::ByOmega {
                omega: 0.4,
                tau: 0.1,
            }),
            Decision::Selected(Selected::Pinned),
            Decision::Selected(Selected::Fallback { omega: 0.05 }),
            Decision::Selected(Selected::Unfiltered),
            Decision::Linked(Linked::Analysis),
            Decision::Linked(Linked::Persisted),
            Decision::Linked(Linked::Human),
            below(),
            Decision::Dropped(Dropped::Excluded),
            Decision::Dropped(Dropped::Stale(Stale::Snapshot)),
            Decision::Dropped(Dropped::Stale(Stale::Relays {
                object: "tray".into(),
            })),
            Decision::Dropped(Dropped::Stale(Stale::Follows {
                frame: "pan".into(),
            })),
            Decision::Unlinked,
        ];
        for d in &all {
            let text = serde_json::to_string(d).expect("serialise");
            let back: Decision = serde_json::from_str(&text).expect("deserialise");
            assert_eq!(&back, d, "{text}");
        }
        let v = serde_json::to_value(&all[11]).expect("value");
        assert_eq!(
            v,
            serde_json::json!({"kind": "dropped", "by": "stale", "rule": "follows", "frame": "pan"})
        );
        let v = serde_json::to_value(&all[0]).expect("value");
        assert_eq!(
            v,
            serde_json::json!({"kind": "selected", "by": "omega", "omega": 0.4, "tau": 0.1})
        );
    }

    #[test]
    fn the_first_verdict_of_the_final_state_decides_and_the_rest_is_history() {
        // A human excluding a frame ω dropped anyway: ω decided.
        let mut r = Ruling::new(below());
        r.decide(Decision::Dropped(Dropped::Excluded));
        assert_eq!(r.decision, below());
        assert_eq!(r.history, [Decision::Dropped(Dropped::Excluded)]);
        // A pin overrules ω.
        let mut r = Ruling::new(below());
        r.decide(Decision::Selected(Selected::Pinned));
        assert_eq!(r.decision, Decision::Selected(Selected::Pinned));
        assert_eq!(r.history, [below()]);
        // A stale pass drops a fallback: the stale rule decides; both earlier verdicts are
        // history in pipeline order.
        let mut r = Ruling::new(below());
        r.decide(Decision::Selected(Selected::Fallback { omega: 0.05 }));
        r.decide(Decision::Dropped(Dropped::Stale(Stale::Snapshot)));
        assert_eq!(
            r.decision,
            Decision::Dropped(Dropped::Stale(Stale::Snapshot))
        );
        assert_eq!(
            r.history,
            [
                below(),
                Decision::Selected(Selected::Fallback { omega: 0.05 })
            ]
        );
        // Excluding a linked frame is recorded, and it stays linked.
        let mut r = Ruling::new(Decision::Linked(Linked::Analysis));
        r.note(Decision::Dropped(Dropped::Excluded));
        assert_eq!(r.decision, Decision::Linked(Linked::Analysis));
        assert!(r.history[0].by_human());
    }
}
