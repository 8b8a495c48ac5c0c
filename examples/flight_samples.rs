//! `cargo run --release --example flight_samples -- LOG SOURCE > out.csv`:
//! the gated flight samples of one log as the estimators get them (short
//! holes filled), as CSV on stdout, with the reference of `SOURCE` (an
//! `input.reference_source` name: `rcin`, `att`, `ntun`, `pscn`, `auto`,
//! ...). Run once per source and join on `t_s` to set several reference
//! families beside each other: what docs/real-flights.md's prototypes of
//! other instruments and fits read.

use massest::config::ReferenceSource;
use massest::ingest::read_log;
use massest::sample::Input;
use massest::settings;
use std::io::Write;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (Some(path), Some(source)) = (args.next(), args.next()) else {
        anyhow::bail!("usage: flight_samples LOG SOURCE");
    };
    let source: ReferenceSource = serde_json::from_value(serde_json::Value::String(source))?;
    let mut c = settings::defaults();
    c.input.reference_source = source;
    let cfg = settings::reader(&c);
    let bytes = std::fs::read(&path)?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(
        out,
        "t_s,sensor_s,period_s,new_segment,gyro_r,accel_r,ref_r,gyro_p,accel_p,ref_p"
    )?;
    let mut err = None;
    read_log(&bytes[..], &cfg, |input| {
        let Input::Sample(s) = input else { return };
        for f in s.with_fill() {
            let [r, p] = f.axes;
            let line = writeln!(
                out,
                "{:.6},{:.6},{:.6},{},{},{},{},{},{},{}",
                f.t_s,
                f.sensor_s,
                f.period_s,
                u8::from(f.new_segment),
                r.gyro,
                r.accel,
                r.reference,
                p.gyro,
                p.accel,
                p.reference
            );
            if let Err(e) = line {
                err.get_or_insert(e);
            }
        }
    })?;
    if let Some(e) = err {
        return Err(e.into());
    }
    out.flush()?;
    Ok(())
}
