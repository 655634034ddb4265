//! A rosbag2 directory: its MCAP files in `metadata.yaml`'s order, and its version.

use std::path::{Path, PathBuf};

use crate::error::{BagError, Result};

/// A rosbag2 directory's list of files (`metadata.yaml`), with its version.
pub(super) fn rosbag2_files(dir: &Path) -> Result<(Vec<PathBuf>, Option<u64>)> {
    let meta = dir.join("metadata.yaml");
    if meta.is_file() {
        let text = std::fs::read_to_string(&meta).map_err(|e| BagError::io(&meta, e))?;
        let bad = |reason: String| BagError::BadRosbag2Metadata {
            path: meta.clone(),
            reason,
        };
        let v: serde_yaml::Value =
            serde_yaml::from_str(&text).map_err(|e| bad(format!("not YAML: {e}")))?;
        let info = v
            .get("rosbag2_bagfile_information")
            .ok_or_else(|| bad("no rosbag2_bagfile_information".to_owned()))?;
        let version = info.get("version").and_then(serde_yaml::Value::as_u64);
        if let Some(storage) = info
            .get("storage_identifier")
            .and_then(serde_yaml::Value::as_str)
        {
            if storage != "mcap" {
                return Err(bad(format!(
                    "storage `{storage}`: only MCAP storage is supported"
                )));
            }
        }
        if let Some(mode) = info
            .get("compression_mode")
            .and_then(serde_yaml::Value::as_str)
        {
            if mode.eq_ignore_ascii_case("file") {
                return Err(bad(
                    "file-compressed bags are not supported (decompress the files first)"
                        .to_owned(),
                ));
            }
        }
        let files: Vec<PathBuf> = info
            .get("relative_file_paths")
            .and_then(serde_yaml::Value::as_sequence)
            .ok_or_else(|| bad("no relative_file_paths".to_owned()))?
            .iter()
            .filter_map(serde_yaml::Value::as_str)
            .map(|p| dir.join(p))
            .collect();
        if files.is_empty() {
            return Err(bad("relative_file_paths is empty".to_owned()));
        }
        return Ok((files, version));
    }
    // No metadata.yaml: take the directory's .mcap files in name order.
    let mut files = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))?;
    for e in entries {
        let e = e.map_err(|e| BagError::io(dir, e))?;
        let p = e.path();
        if p.extension().is_some_and(|x| x == "mcap") && p.is_file() {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(BagError::NotABag {
            path: dir.to_owned(),
            reason: "no metadata.yaml and no .mcap files".to_owned(),
        });
    }
    Ok((files, None))
}
