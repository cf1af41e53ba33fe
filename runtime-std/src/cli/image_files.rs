//! The images a batch command runs over: files named on the command line
//! and the image files found in folders, each with the name its outputs
//! are keyed by.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::paths::{has_image_extension, IMAGE_EXTENSIONS};
use super::CliError;

/// One image of a batch.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImageFile {
    /// Where it is read from.
    pub path: PathBuf,
    /// Its name in the outputs: the path below the folder it was found in
    /// (`/`-separated, as COLMAP and HLoc name images), or the file name of
    /// an image given directly.
    pub name: String,
}

/// The images of `inputs`: a file is taken as it is (whatever its
/// extension, so a bad file is reported rather than ignored); a folder
/// gives its image files and those of its subfolders (links to folders
/// are not followed), sorted by name.
///
/// # Errors
/// [`CliError::Usage`] naming the input that does not exist or cannot be
/// listed, a folder without images, or two images whose names collide.
pub fn collect(inputs: &[PathBuf]) -> Result<Vec<ImageFile>, CliError> {
    let mut by_name: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut order = Vec::new();
    for input in inputs {
        let found = if input.is_dir() {
            let mut files = Vec::new();
            walk(input, input, &mut files)?;
            if files.is_empty() {
                return Err(CliError::Usage(format!(
                    "{} holds no images ({})",
                    input.display(),
                    IMAGE_EXTENSIONS.join(", ")
                )));
            }
            files.sort();
            files
        } else if input.is_file() {
            let name = input
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| input.display().to_string());
            vec![(name, input.clone())]
        } else {
            return Err(CliError::Usage(format!(
                "{}: no such file or folder",
                input.display()
            )));
        };
        for (name, path) in found {
            if let Some(first) = by_name.get(&name) {
                return Err(CliError::Usage(format!(
                    "{} and {} would both be named `{name}` in the outputs: give them \
                     from different folders, or rename one",
                    first.display(),
                    path.display()
                )));
            }
            by_name.insert(name.clone(), path.clone());
            order.push(ImageFile { path, name });
        }
    }
    Ok(order)
}

/// Appends `(name relative to root, path)` of every image file below `dir`.
fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) -> Result<(), CliError> {
    let unreadable =
        |e: std::io::Error| CliError::Usage(format!("cannot list {}: {e}", dir.display()));
    for entry in std::fs::read_dir(dir).map_err(unreadable)? {
        let entry = entry.map_err(unreadable)?;
        let path = entry.path();
        // The entry's own type: a link to a folder is not followed, so a
        // link loop cannot make the walk endless.
        if entry.file_type().map_err(unreadable)?.is_dir() {
            walk(root, &path, out)?;
        } else if path.is_file() && has_image_extension(&path) {
            let relative = path.strip_prefix(root).unwrap_or(&path);
            let name = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            out.push((name, path));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(path: &Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, b"x").unwrap();
    }

    #[test]
    fn folders_give_their_images_sorted_with_names_below_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("set");
        touch(&root.join("b.png"));
        touch(&root.join("a.JPG"));
        touch(&root.join("notes.txt"));
        touch(&root.join("sub/c.pgm"));
        let files = collect(std::slice::from_ref(&root)).unwrap();
        let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["a.JPG", "b.png", "sub/c.pgm"]);
        assert_eq!(files[2].path, root.join("sub/c.pgm"));
    }

    #[test]
    fn a_file_is_taken_whatever_its_extension() {
        let dir = tempfile::tempdir().unwrap();
        let odd = dir.path().join("photo.bin");
        touch(&odd);
        let files = collect(std::slice::from_ref(&odd)).unwrap();
        assert_eq!(
            files,
            [ImageFile {
                path: odd,
                name: "photo.bin".into()
            }]
        );
    }

    #[test]
    fn colliding_names_missing_inputs_and_empty_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("x/a.png"), dir.path().join("y/a.png"));
        touch(&a);
        touch(&b);
        let err = collect(&[a, b]).unwrap_err().to_string();
        assert!(err.contains("would both be named `a.png`"), "{err}");
        let err = collect(&[dir.path().join("nope")]).unwrap_err().to_string();
        assert!(err.contains("no such file or folder"), "{err}");
        let empty = dir.path().join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let err = collect(&[empty]).unwrap_err().to_string();
        assert!(err.contains("holds no images"), "{err}");
    }
}
