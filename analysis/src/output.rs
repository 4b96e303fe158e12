//! Writing figures and reports as the results files are written: atomically. Each file goes
//! to a temporary file of its own beside it (`.<name>.tmp-<random>`, the core's form),
//! written in full and synced, then renamed over the old one; a write that fails (a full
//! disk) removes its temporary file. A reader, or the next `stps plot`, finds the old file or
//! the new one, never part of one.
//!
//! A figure is drawn into memory first ([`write_figure`]): PNG through plotters' bitmap
//! backend and the `image` crate's encoder, SVG as a string, so that every write error is
//! seen (plotters' own file output drops the errors of its last buffered write).

use crate::error::AnalysisError;
use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically (see the module docs).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AnalysisError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.tmp-");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    // tempfile's default is 0o600; figures are for others to read, as `File::create` makes them.
    #[cfg(unix)]
    builder
        .permissions(<std::fs::Permissions as std::os::unix::fs::PermissionsExt>::from_mode(0o666));
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| AnalysisError::io(dir, e))?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_data())
        .map_err(|e| AnalysisError::io(path, e))?;
    tmp.persist(path)
        .map_err(|e| AnalysisError::io(path, e.error))?;
    #[cfg(unix)]
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| AnalysisError::io(dir, e))?;
    Ok(())
}

/// Something drawn onto a drawing area of any plotters backend.
pub(crate) trait Drawable {
    /// Draw onto `root` (already sized); errors come back as text.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// Draw `figure` as `<base>.png` and `<base>.svg` of `width` x `height` pixels, each written
/// atomically; returns the two files.
pub(crate) fn write_figure(
    figure: &impl Drawable,
    base: &Path,
    width: u32,
    height: u32,
) -> Result<Vec<PathBuf>, AnalysisError> {
    crate::style::ensure_font()?;
    let png = base.with_extension("png");
    let svg = base.with_extension("svg");
    let plot_err = |path: &Path, message: String| AnalysisError::Plot {
        path: path.to_path_buf(),
        message,
    };
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        figure.draw(&root).map_err(|m| plot_err(&png, m))?;
    }
    let mut encoded = Vec::new();
    image::codecs::png::PngEncoder::new(&mut encoded)
        .write_image(&pixels, width, height, image::ColorType::Rgb8)
        .map_err(|e| plot_err(&png, e.to_string()))?;
    write_atomic(&png, &encoded)?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        figure.draw(&root).map_err(|m| plot_err(&svg, m))?;
    }
    write_atomic(&svg, text.as_bytes())?;
    Ok(vec![png, svg])
}

#[cfg(test)]
mod tests {
    use super::write_atomic;

    #[test]
    fn a_write_replaces_the_file_and_leaves_nothing_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("figure.svg");
        std::fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("figure.svg")]);
    }
}
