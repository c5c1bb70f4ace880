//! `cargo xtask test`: the README's test command — every cargo test of the workspace, then the
//! Python package: `pip install ./crates/igmn-py` into a virtual environment under
//! `target/py-venv` (numpy, pytest, scikit-learn and river from PyPI; maturin builds the wheel)
//! and its pytest suite (with the release `igmn` binary for the CLI round trips and the
//! docstrings' examples), then the package's example script and the README's Python block.

use std::path::Path;
use std::process::Command;

use super::{cargo, root, run_checked};

/// The Python interpreter to build the environment with: `$PYTHON`, else `python3`.
fn python() -> String {
    std::env::var("PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Runs the tests; `python` false skips the Python package (`--no-python`).
pub fn run(python_too: bool) -> Result<(), String> {
    let mut t = cargo();
    t.args(["test", "--workspace"]);
    run_checked(t, "cargo test --workspace")?;
    if !python_too {
        return Ok(());
    }
    let root = root();
    let mut cli = cargo();
    cli.args(["build", "--release", "-p", "igmn-cli"]);
    run_checked(cli, "cargo build --release -p igmn-cli")?;
    let venv = root.join("target/py-venv");
    let bin = venv.join("bin");
    if !bin.join("python").exists() {
        let mut v = Command::new(python());
        v.args(["-m", "venv"]).arg(&venv);
        run_checked(
            v,
            "python3 -m venv target/py-venv (Python 3.9 or later with venv)",
        )?;
    }
    let pip = |args: &[&str], what: &str| -> Result<(), String> {
        let mut c = Command::new(bin.join("python"));
        c.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(args)
        .current_dir(&root);
        run_checked(c, what)
    };
    pip(
        &["numpy", "pytest", "scikit-learn>=1.6", "river"],
        "pip install numpy pytest scikit-learn river",
    )?;
    pip(
        &["--force-reinstall", "--no-deps", "./crates/igmn-py"],
        "pip install ./crates/igmn-py",
    )?;
    let igmn = root.join("target/release/igmn");
    let mut pytest = Command::new(bin.join("python"));
    pytest
        .args(["-m", "pytest", "-q", "crates/igmn-py/tests"])
        .env("IGMN_CLI", &igmn)
        .current_dir(&root);
    run_checked(pytest, "pytest crates/igmn-py/tests")?;
    let mut example = Command::new(bin.join("python"));
    example
        .arg("crates/igmn-py/examples/quickstart.py")
        .current_dir(&root);
    run_checked(example, "python crates/igmn-py/examples/quickstart.py")?;
    let mut readme = Command::new(bin.join("python"));
    readme
        .arg("-c")
        .arg(readme_python(&root.join("README.md"))?)
        .current_dir(std::env::temp_dir());
    run_checked(readme, "the README's Python example")
}

/// The README's first ```python block.
fn readme_python(readme: &Path) -> Result<String, String> {
    let text = std::fs::read_to_string(readme).map_err(|e| format!("README.md: {e}"))?;
    let start = text
        .find("```python\n")
        .ok_or("README.md has no ```python block")?
        + "```python\n".len();
    let len = text[start..]
        .find("```")
        .ok_or("README.md: unterminated ```python block")?;
    Ok(text[start..start + len].to_string())
}
