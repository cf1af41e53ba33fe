//! Output paths, checked before any work: their folder must exist, and a
//! picture's format follows its extension. Also the image files of an input
//! folder.

use std::path::{Path, PathBuf};

use image::ImageFormat;
use liftfeat::Error;

use super::CliError;

/// Image file extensions read from a folder, lower case.
pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "ppm", "pgm", "pnm"];

/// Picture extensions and their formats, lower case.
const PICTURE_FORMATS: [(&str, ImageFormat); 3] = [
    ("png", ImageFormat::Png),
    ("jpg", ImageFormat::Jpeg),
    ("jpeg", ImageFormat::Jpeg),
];

/// The picture format of `path`'s extension.
///
/// # Errors
/// [`CliError::Usage`] listing the accepted extensions.
pub fn picture_format(flag: &str, path: &Path) -> Result<ImageFormat, CliError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    PICTURE_FORMATS
        .iter()
        .find(|(e, _)| ext.as_deref() == Some(*e))
        .map(|&(_, f)| f)
        .ok_or_else(|| {
            let names: Vec<String> = PICTURE_FORMATS
                .iter()
                .map(|(e, _)| format!(".{e}"))
                .collect();
            CliError::Usage(format!(
                "{flag} {}: a picture is written as {}; use one of these extensions",
                path.display(),
                names.join(", ")
            ))
        })
}

/// Checks that `path` (given to `flag`) can be created: its folder exists
/// and it is not itself a folder.
///
/// # Errors
/// [`CliError::Usage`] naming the flag and the folder.
pub fn check_output(flag: &str, path: &Path) -> Result<(), CliError> {
    if path.is_dir() {
        return Err(CliError::Usage(format!(
            "{flag} {}: is a folder; give a file name",
            path.display()
        )));
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(CliError::Usage(format!(
            "{flag} {}: the folder {} does not exist",
            path.display(),
            folder.display()
        )));
    }
    Ok(())
}

/// [`check_output`] and [`picture_format`] of an optional picture path.
///
/// # Errors
/// As those two.
pub fn check_picture(flag: &str, path: Option<&Path>) -> Result<(), CliError> {
    if let Some(p) = path {
        check_output(flag, p)?;
        picture_format(flag, p)?;
    }
    Ok(())
}

/// [`check_output`] of each given `(flag, path)`.
///
/// # Errors
/// As [`check_output`].
pub fn check_outputs(outputs: &[(&str, Option<&Path>)]) -> Result<(), CliError> {
    for (flag, path) in outputs {
        if let Some(p) = path {
            check_output(flag, p)?;
        }
    }
    Ok(())
}

/// Whether `path` has one of the [`IMAGE_EXTENSIONS`] (any case).
pub fn has_image_extension(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.as_str()))
}

/// The files of `dir` (not its subfolders) with an image extension
/// ([`IMAGE_EXTENSIONS`], any case), sorted by name.
///
/// # Errors
/// [`Error::EvalData`] if the folder cannot be read.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let data = |reason: String| Error::EvalData {
        path: dir.to_path_buf(),
        reason,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| data(e.to_string()))? {
        let path = entry.map_err(|e| data(e.to_string()))?.path();
        if path.is_file() && has_image_extension(&path) {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picture_formats_follow_the_extension() {
        assert_eq!(
            picture_format("--out", Path::new("a.PNG")).ok(),
            Some(ImageFormat::Png)
        );
        assert_eq!(
            picture_format("--out", Path::new("a.jpg")).ok(),
            Some(ImageFormat::Jpeg)
        );
        assert_eq!(
            picture_format("--out", Path::new("a.jpeg")).ok(),
            Some(ImageFormat::Jpeg)
        );
        let err = picture_format("--out", Path::new("a.gif"))
            .unwrap_err()
            .to_string();
        assert!(err.contains(".png, .jpg, .jpeg"), "{err}");
        assert!(picture_format("--out", Path::new("a")).is_err());
    }

    #[test]
    fn a_missing_folder_is_refused() {
        let err = check_output("--json", Path::new("/nonexistent/dir/m.json"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--json") && err.contains("does not exist"),
            "{err}"
        );
        assert!(check_output("--json", Path::new("m.json")).is_ok());
        assert!(check_output("--json", Path::new("/")).is_err());
    }
}
