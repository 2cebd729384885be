//! The code behind the file dialogs: parsing what was opened, writing what is saved. The
//! dialogs themselves (rfd, native only) are thin wrappers, kept out of the tests.

use crate::model::Family;
use eframe::egui;

/// What a file dialog opens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    FamilyCsv,
    SessionJson,
    RecordCsv,
}

/// Parses a family CSV (label,K,tau,theta[,amplitude_rev]); `source` names it in errors.
pub fn parse_family_csv(text: &str, source: &str) -> Result<Family, String> {
    let family = Family::from_csv_str(text, source).map_err(|e| e.to_string())?;
    family.validate().map_err(|e| format!("{source}: {e}"))?;
    Ok(family)
}

/// Encodes an RGBA8 image as PNG bytes.
pub fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, String> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(out)
}

/// Saves an egui screenshot as PNG, cropped to `crop` (pixels) when given.
pub fn save_color_image_png(
    image: &egui::ColorImage,
    crop: Option<egui::Rect>,
    path: &std::path::Path,
) -> Result<(), String> {
    let [w, h] = image.size;
    let (x0, y0, x1, y1) = match crop {
        Some(r) => (
            (r.min.x.max(0.0) as usize).min(w),
            (r.min.y.max(0.0) as usize).min(h),
            (r.max.x.max(0.0) as usize).min(w),
            (r.max.y.max(0.0) as usize).min(h),
        ),
        None => (0, 0, w, h),
    };
    if x1 <= x0 || y1 <= y0 {
        return Err("nothing to export".into());
    }
    let mut rgba = Vec::with_capacity((x1 - x0) * (y1 - y0) * 4);
    for y in y0..y1 {
        for x in x0..x1 {
            rgba.extend_from_slice(&image.pixels[y * w + x].to_srgba_unmultiplied());
        }
    }
    let png = encode_png((x1 - x0) as u32, (y1 - y0) as u32, &rgba)?;
    std::fs::write(path, png).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Asks for a file to open and reads it: Ok(None) when cancelled.
#[cfg(not(target_arch = "wasm32"))]
pub fn pick_text_file(kind: FileKind) -> Result<Option<(String, String)>, String> {
    let dialog = match kind {
        FileKind::FamilyCsv => rfd::FileDialog::new().add_filter("Family CSV", &["csv"]),
        FileKind::SessionJson => rfd::FileDialog::new().add_filter("Session JSON", &["json"]),
        FileKind::RecordCsv => rfd::FileDialog::new().add_filter("Record CSV (t,r,u,y)", &["csv"]),
    };
    let Some(path) = dialog.pick_file() else {
        return Ok(None);
    };
    let source = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{source}: cannot read: {e}"))?;
    Ok(Some((text, source)))
}

/// Asks where to save.
#[cfg(not(target_arch = "wasm32"))]
pub fn pick_save_path(name: &str, filter: &str, ext: &str) -> Option<std::path::PathBuf> {
    rfd::FileDialog::new()
        .set_file_name(name)
        .add_filter(filter, &[ext])
        .save_file()
}

/// Asks where to save and writes the bytes: the path written, None when cancelled.
#[cfg(not(target_arch = "wasm32"))]
pub fn save_bytes_with_dialog(
    name: &str,
    filter: &str,
    ext: &str,
    bytes: &[u8],
) -> Result<Option<String>, String> {
    let Some(path) = pick_save_path(name, filter, ext) else {
        return Ok(None);
    };
    std::fs::write(&path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(Some(path.display().to_string()))
}
