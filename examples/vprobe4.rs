use massest::detect::Severity;
use massest::pipeline::Pipeline;
use massest::sim::{Mismatch, PayloadStep, Scenario, VerticalScenario, simulate};
fn scen(mass: f64, seed: u64, dur: f64, mismatch: bool) -> Scenario {
    let mut s = Scenario::paper(mass, seed).with_duration(dur);
    if mismatch {
        s.mismatch = Mismatch::test_vehicle();
        s.gamma = 0.5;
    }
    s.vertical = Some(VerticalScenario::quad(0.455));
    s
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kg: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(0.127);
    let mismatch = args.iter().any(|a| a == "--mismatch");
    let cfg = massest::settings::defaults();
    let ccfg = massest::settings::calibrate(&cfg, None);
    let mut pc = massest::settings::pipeline(&cfg);
    pc.detector.max_mass_kg = 0.55;
    pc.detector.payload_step_kg = 0.04;
    let pc = pc.with_thrust_channel();
    for seed in 0..10u64 {
        let cal = simulate(&scen(0.455, 500 + seed, 90.0, mismatch));
        let laws = massest::calibrate::calibrate_samples("cal", 0.455, cal.samples(), &ccfg, 0)
            .unwrap()
            .laws();
        let mut s = scen(0.455, 1000 + seed, 90.0, mismatch);
        if kg != 0.0 {
            s.payload = Some(PayloadStep { at_s: 45.0, kg });
        }
        let f = simulate(&s);
        let mut p = Pipeline::new(pc.clone(), s.ts, 1, Some(laws))
            .unwrap()
            .with_thrust(pc.thrust)
            .unwrap();
        let mut lines = Vec::new();
        for x in f.samples() {
            if let Some(o) = p.push_sample(&x) {
                for a in &o.alerts {
                    if a.severity != Severity::Info {
                        lines.push(format!("{:.1} {:?} {}", a.t_s - 45.0, a.severity, a.text));
                    }
                }
            }
        }
        let ch: Vec<String> = p
            .changes()
            .iter()
            .map(|c| {
                format!(
                    "{:?} t{:.1} d{:.1} {:?}",
                    c.channel,
                    c.t_s - 45.0,
                    c.detected_t_s - 45.0,
                    c.delta.map(|d| (d.mass, d.sd()))
                )
            })
            .collect();
        println!(
            "seed {seed}: {} | {}",
            lines
                .iter()
                .take(3)
                .cloned()
                .collect::<Vec<_>>()
                .join(" ; "),
            ch.join(" ; ")
        );
    }
}
