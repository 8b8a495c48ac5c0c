//! The thrust channel on the sixteen real flights of the shared data
//! (`../shared/data/real-flight-logs/`, not committed; a missing file
//! fails): issue 18's real-flight Done-when, no alert and no thrust
//! change, since no payload changed in any of them. Replayed with
//! `estimator.thrust_channel = true`, uncalibrated and with a drag
//! calibration from a simulated flight (with one, a thrust change is
//! sized and warned of: an alert).
//!
//! None decides a false change now (docs/thrust.md). The measured climb
//! rate and the phase gate's descent and airspeed limits took out
//! peterbarker_3's (a strong wind); the gate's climb limit and the share
//! of a block the sample gate must pass took out erle 181's (a STABILIZE
//! flight's punch-outs at 2 to 6 m/s and 3 to 4 rad/s after a fall); the
//! smallest change decided without a logged voltage (20 %) erle 103's
//! (+18 %, a climb at 1.7 m/s with a reversal, the command up 40 %, the
//! pack's sag not logged). [`OPEN`] is where a flight allowed one change
//! would be named, so that the test fails when it raises more, or when
//! any other flight raises anything.

use massest::pipeline::Channel;
use massest::replay::{FileStatus, Summary};
use massest::settings;
mod support;
use support::real_flights::{dir, names, run, simulated_calibration};

/// The flights with a false thrust change left (docs/thrust.md): at most
/// one change each, never an alert uncalibrated.
const OPEN: [&str; 0] = [];

fn thrust_changes(s: &Summary) -> usize {
    s.changes
        .iter()
        .filter(|c| c.channel == Channel::Thrust)
        .count()
}

/// GIVEN the sixteen real flights WHEN replayed with the thrust channel
/// on THEN none raises an alert uncalibrated, none but the [`OPEN`] ones
/// a thrust change (those at most one), and with a calibration none but
/// those an alert.
#[test]
fn the_thrust_channel_raises_nothing_on_the_sixteen_real_flights() {
    let names = names();
    assert_eq!(names.len(), 16, "{}", dir().display());
    for open in OPEN {
        assert!(names.iter().any(|n| n == open), "{open} missing");
    }
    let mut c = settings::defaults();
    c.estimator.thrust_channel = true;
    let cfg = settings::replay(&c);
    let cal = simulated_calibration();
    let half = names.len().div_ceil(2);
    std::thread::scope(|sc| {
        for part in names.chunks(half) {
            let (cfg, cal) = (&cfg, &cal);
            sc.spawn(move || {
                for name in part {
                    let open = OPEN.contains(&name.as_str());
                    let s = run(name, cfg, None);
                    assert!(
                        !matches!(s.status, FileStatus::Error | FileStatus::NotALog),
                        "{name}: {}",
                        s.note
                    );
                    assert!(s.alerts.is_empty(), "{name}: alerts {:?}", s.alerts);
                    let n = thrust_changes(&s);
                    let most = usize::from(open);
                    assert!(n <= most, "{name}: {n} thrust changes {:?}", s.changes);
                    let drag = s.changes.len() - n;
                    assert_eq!(drag, 0, "{name}: drag changes {:?}", s.changes);
                    let k = run(name, cfg, Some(cal));
                    if !open {
                        assert!(k.alerts.is_empty(), "{name}: alerts {:?}", k.alerts);
                        assert!(k.changes.is_empty(), "{name}: {:?}", k.changes);
                    }
                }
            });
        }
    });
}
