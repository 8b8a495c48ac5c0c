//! The thrust channel's settings of the examples that sweep them.

use massest::estimate::thrust::ThrustConfig;

/// The default settings with the fields of the JSON object in the
/// environment variable THRUST_CFG over them (a sweep without a rebuild).
pub fn config() -> anyhow::Result<ThrustConfig> {
    let mut v = serde_json::to_value(ThrustConfig::default())?;
    if let Ok(over) = std::env::var("THRUST_CFG") {
        let over: serde_json::Value = serde_json::from_str(&over)?;
        merge(&mut v, over);
    }
    Ok(serde_json::from_value(v)?)
}

fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                merge(b.entry(k).or_insert(serde_json::Value::Null), v);
            }
        }
        (b, o) => *b = o,
    }
}
