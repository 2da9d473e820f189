//! `--gripper actions` against franka_gripper's action protocol as rmw_cyclonedds_cpp puts it
//! on the wire: the twin's Cyclone DDS server (twin/dynamac_twin/ros/actions.py) with a
//! scripted hand whose fingers stop at 6 cm (a cube) when they grasp. Runs when
//! `DYNAMAC_INTEROP_PYTHON` names a Python with cyclonedds (CI's venv); skipped otherwise.
#![cfg(feature = "ros2")]
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use dynamac_recorder::live::DdsOptions;
use dynamac_safety::GraspConfig;
use dynamac_workflows::gripper_actions::GripperActions;

struct Reap(Child);
impl Drop for Reap {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

const SERVER: &str = r#"
import sys, time
from dynamac_twin.ros import dds
from dynamac_twin.ros.actions import GripperActionServer, GripperProgress
class Hand:
    def __init__(self): self.w = {}
    def start_move(self, arm, width, speed): self.w[arm] = width
    def start_grasp(self, arm, width, speed, force, eps_inner, eps_outer): self.w[arm] = 0.06
    def poll(self, arm): return GripperProgress(done=True, width=self.w.get(arm, 0.08), success=True)
srv = GripperActionServer(dds.participant(int(sys.argv[1]), True), ["left"], Hand())
print("serving", flush=True)
t0 = time.monotonic()
while time.monotonic() - t0 < 60:
    srv.spin_once(); time.sleep(0.002)
"#;

fn wait_state(g: &mut GripperActions, want: &str, timeout: Duration) -> String {
    let t0 = Instant::now();
    loop {
        g.poll();
        let s = g.states()[0].state.clone();
        if s.contains(want) || t0.elapsed() > timeout {
            return s;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_grasp_on_the_cube_succeeds_a_far_width_fails_and_a_move_opens() {
    let Some(py) = std::env::var_os("DYNAMAC_INTEROP_PYTHON") else {
        eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipped");
        return;
    };
    let twin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../twin");
    let domain = 146u16;
    let mut server = Command::new(py)
        .arg("-c")
        .arg(SERVER)
        .arg(domain.to_string())
        .env("PYTHONPATH", &twin)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    use std::io::BufRead;
    std::io::BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.contains("serving"), "{line}");
    let _server = Reap(server);
    let dds_opts = DdsOptions {
        domain_id: domain,
        loopback_only: true,
    };
    let arms = vec!["left".to_string()];
    let cube = GraspConfig {
        width: 0.06,
        epsilon_inner: 0.01,
        epsilon_outer: 0.01,
        ..GraspConfig::default()
    };
    let mut g = GripperActions::new(&dds_opts, &arms, cube).unwrap();
    // Discovery: re-send until the first answer comes (a goal sent before the server's
    // readers matched is lost on a volatile topic).
    // Each try opens a millimetre further, so every one is a move.
    let t0 = Instant::now();
    let mut opened = String::new();
    for k in 0..20 {
        if t0.elapsed() > Duration::from_secs(20) {
            break;
        }
        g.command("left", 0.06 + 1e-3 * k as f64);
        opened = wait_state(&mut g, "move ok", Duration::from_secs(1));
        if opened.contains("move ok") {
            break;
        }
    }
    assert!(opened.contains("move ok"), "{opened}");
    g.command("left", 0.0);
    let grasped = wait_state(&mut g, "grasp ", Duration::from_secs(5));
    let grasped = if grasped.contains("sent") {
        wait_state(&mut g, "grasp ok", Duration::from_secs(5))
    } else {
        grasped
    };
    assert_eq!(grasped, "grasp ok");
    // Expecting a 2 cm object: the fingers stop at 6 cm, outside 2 ± 1 cm.
    let far = GraspConfig {
        width: 0.02,
        ..cube
    };
    let mut g2 = GripperActions::new(&dds_opts, &arms, far).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    g2.command("left", 0.08);
    let _ = wait_state(&mut g2, "move ok", Duration::from_secs(5));
    g2.command("left", 0.0);
    let t1 = Instant::now();
    let failed = loop {
        let s = wait_state(&mut g2, "FAILED", Duration::from_millis(200));
        if s.contains("FAILED") || t1.elapsed() > Duration::from_secs(5) {
            break s;
        }
    };
    eprintln!("far grasp: {failed}");
    assert!(failed.starts_with("grasp FAILED"), "{failed}");
    assert_eq!(g2.states()[0].failed_grasps, 1);
}
