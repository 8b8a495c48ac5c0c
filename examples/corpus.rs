//! `cargo run --release --example corpus -- --out DIR`: writes every case
//! of the bad-input corpus (tests/support/corpus.rs) as DIR/CASE.tlog and
//! DIR/CASE.udp (each datagram a 4-byte big-endian length, then its
//! bytes), every case of the onboard formats (tests/support/onboard_corpus.rs)
//! as DIR/CASE.ulg or DIR/CASE.bin, and DIR/README.md with what each case
//! does. A test fixture, not part of the shipped binary.

#[path = "../tests/support/corpus.rs"]
#[allow(dead_code)]
mod corpus;
#[path = "../tests/support/onboard_corpus.rs"]
#[allow(dead_code)]
mod onboard_corpus;

use anyhow::Context;
use clap::Parser;
use corpus::{cases, datagram_file, tlog};
use std::path::PathBuf;

/// Writes the bad-input corpus.
#[derive(Debug, Parser)]
pub struct Args {
    /// Directory to write into.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the clean flight.
    #[arg(long, default_value_t = 5)]
    pub seed: u64,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let (out, seed) = (a.out, a.seed);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut readme =
        String::from("# massest bad-input corpus\n\n| case | damage |\n| --- | --- |\n");
    for c in cases(seed) {
        for (ext, bytes) in [("tlog", tlog(&c)), ("udp", datagram_file(&c))] {
            let p = out.join(format!("{}.{ext}", c.name));
            std::fs::write(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
        }
        readme += &format!("| {} | {} |\n", c.name, c.damage);
    }
    for c in onboard_corpus::onboard_cases(seed) {
        let p = out.join(format!("{}.{}", c.name, c.format.ext()));
        std::fs::write(&p, &c.bytes).with_context(|| format!("writing {}", p.display()))?;
        readme += &format!("| {} | {} |\n", c.name, c.damage);
    }
    std::fs::write(out.join("README.md"), readme)?;
    println!("wrote the corpus to {}", out.display());
    Ok(())
}
