//! Where the shipped assets are, from any working directory.

use std::path::PathBuf;

/// Where the assets are: `BTO_SIM_ASSETS`, else `./assets` when it holds
/// them, else `assets/` beside the executable, else the source tree's.
pub fn asset_root() -> PathBuf {
    if let Ok(p) = std::env::var("BTO_SIM_ASSETS") {
        return PathBuf::from(p);
    }
    let cwd = PathBuf::from("assets");
    if cwd.join("shaders").is_dir() {
        return std::path::absolute(&cwd).unwrap_or(cwd);
    }
    // Beside the executable (an installed copy).
    if let Some(dir) = std::env::current_exe().ok().and_then(|e| e.parent().map(|p| p.join("assets")))
        && dir.join("shaders").is_dir()
    {
        return dir;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// A path as given when it exists; otherwise, for a path under `assets/`
/// (the defaults), the same file under the asset root, so that commands
/// work from any working directory.
pub fn resolve_asset(path: &std::path::Path) -> std::path::PathBuf {
    if path.exists() {
        return path.to_path_buf();
    }
    match path.strip_prefix("assets") {
        Ok(rest) => {
            let p = asset_root().join(rest);
            if p.exists() { p } else { path.to_path_buf() }
        }
        Err(_) => path.to_path_buf(),
    }
}
