//! The manual workflow: `PROMPTS.md` tells a person what to paste into a chat UI and where to save
//! each answer, so the replay backend can pick it up (`hairgen views` writes it).

use std::path::{Path, PathBuf};

use crate::cache::write_atomic;
use crate::error::ClientError;
use crate::prompts::PromptSet;
use crate::types::PromptKind;

/// Name of the instructions file written into the views folder.
pub const PROMPTS_MD: &str = "PROMPTS.md";

/// The text of `PROMPTS.md` for `views` (e.g. `front`, `left`, ...), sized `width × height` pixels.
pub fn prompts_markdown(views: &[&str], prompts: &PromptSet, width: u32, height: u32) -> String {
    let mut s = String::new();
    s.push_str("# Manual LMM step\n\n");
    s.push_str(
        "hairgen needs three kinds of annotated images per view. You can make them with any image model \
         that edits pictures (Gemini / \"Nano Banana\", ChatGPT, ...): for each view and each prompt below, \
         attach the render, paste the prompt, download the answer and save it under the name given in the \
         table, in this folder. Then run hairgen again with the replay backend (`--lmm replay`).\n\n",
    );
    s.push_str(&format!(
        "Rules:\n\n\
         - Every answer must have the render's **aspect ratio** (the render is {width}×{height} pixels); \
         any size works, such as the 1024 px or more image models return: hairgen resamples it, and \
         registers an answer whose subject moved or grew a little back onto the render. Another aspect \
         ratio stops hairgen with an error naming the file (crop or pad it, do not stretch it).\n\
         - Save as **PNG** with the exact file name.\n\
         - Skipping is fine: a missing file means \"no evidence from that view\". A view without a parting \
         line or without tied hair needs no `.parting.png` / `.constrained.png`.\n\
         - Check the answer: it must keep every strand where it was; redo it if the model moved or invented hair.\n\n"
    ));
    s.push_str(
        "## Files to create\n\n| attach | prompt | save the answer as |\n| --- | --- | --- |\n",
    );
    for view in views {
        for (i, kind) in PromptKind::ALL.iter().enumerate() {
            s.push_str(&format!(
                "| `{view}.render.png` | {} ({}) | `{}` |\n",
                i + 1,
                kind.title(),
                kind.file_name(view)
            ));
        }
    }
    s.push('\n');
    for (i, kind) in PromptKind::ALL.iter().enumerate() {
        s.push_str(&format!(
            "## Prompt {}: {}\n\nSave as `<view>.{}.png`.\n\n````text\n{}\n````\n\n",
            i + 1,
            kind.title(),
            kind.file_suffix(),
            prompts.get(*kind)
        ));
    }
    s
}

/// Writes `PROMPTS.md` into `views_dir` (atomically) and returns its path.
///
/// # Errors
/// [`ClientError::Io`] when the folder cannot be written.
pub fn write_prompts_md(
    views_dir: &Path,
    views: &[&str],
    prompts: &PromptSet,
    width: u32,
    height: u32,
) -> Result<PathBuf, ClientError> {
    let path = views_dir.join(PROMPTS_MD);
    write_atomic(
        &path,
        prompts_markdown(views, prompts, width, height).as_bytes(),
    )?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_every_file_and_prompt() {
        let dir = tempfile::tempdir().unwrap();
        let prompts = PromptSet::paper();
        let path = write_prompts_md(dir.path(), &["front", "back"], &prompts, 1024, 1024).unwrap();
        let md = std::fs::read_to_string(path).unwrap();
        for name in [
            "front.gray.png",
            "front.parting.png",
            "front.constrained.png",
            "back.gray.png",
            "back.constrained.png",
        ] {
            assert!(md.contains(&format!("`{name}`")), "{name} missing");
        }
        assert!(md.contains("`front.render.png`"));
        assert!(md.contains("1024×1024 pixels"));
        for kind in PromptKind::ALL {
            assert!(
                md.contains(prompts.get(kind)),
                "full prompt text for {kind:?}"
            );
        }
        assert_eq!(md.matches("| `back.render.png` |").count(), 3);
    }
}
