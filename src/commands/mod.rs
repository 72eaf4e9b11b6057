//! One module per subcommand; each `run` returns the exit code.

pub mod analyze;
pub mod bench;
pub mod cloud;
pub mod convert;
pub mod gen_city;
pub mod gui;
pub mod headless;
pub mod plan;
pub mod plan3d;

/// A path as given when it exists; otherwise, for a path under `assets/`
/// (the defaults), the same file under the asset root, so that commands
/// work from any working directory.
pub fn resolve_asset(path: &std::path::Path) -> std::path::PathBuf {
    if path.exists() {
        return path.to_path_buf();
    }
    match path.strip_prefix("assets") {
        Ok(rest) => {
            let p = gui::asset_root().join(rest);
            if p.exists() { p } else { path.to_path_buf() }
        }
        Err(_) => path.to_path_buf(),
    }
}
