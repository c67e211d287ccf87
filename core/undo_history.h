#ifndef FACEWORK_CORE_UNDO_HISTORY_H_
#define FACEWORK_CORE_UNDO_HISTORY_H_

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

namespace facework {

// A linear history of edits on one document, like QUndoStack: Push() applies
// a command and records it; Undo()/Redo() walk the history; pushing after an
// undo discards the undone commands. A clean index marks the state last
// saved, so that a GUI can show "modified". Free of Qt: the GUI wraps each
// command in a QUndoCommand, scripts and tests use the history directly.
//
// Edit is a command interface with
//   void Apply(Document*);  // validates before it mutates: throws
//                           // facework::Error with the document unchanged
//   void Undo(Document*);   // restores the document exactly as it was
//   std::string Text() const;
//   int MergeId() const;    // >= 0: commands of the same id may merge
//   bool MergeWith(const Edit& next);
// (segmentation/edit_commands.h, capture/track_edits.h).
template <typename Document, typename Edit>
class UndoHistory {
 public:
  // The history edits *doc, which must outlive it.
  explicit UndoHistory(Document* doc) : doc_(doc) { FACEWORK_CHECK(doc != nullptr); }

  // Applies edit to the document and records it, merging it into the
  // previous command when both have the same MergeId() >= 0, the previous
  // command is not the clean state, and MergeWith() accepts. If Apply()
  // throws, the error propagates, the document and the history are unchanged.
  void Push(std::unique_ptr<Edit> edit) {
    FACEWORK_CHECK(edit != nullptr);
    edit->Apply(doc_);  // throws with the document unchanged
    commands_.resize(index_);
    if (clean_index_ && *clean_index_ > index_) clean_index_.reset();
    const bool top_is_clean = clean_index_ && *clean_index_ == index_;
    if (index_ > 0 && !top_is_clean && edit->MergeId() >= 0 && commands_.back()->MergeId() == edit->MergeId() &&
        commands_.back()->MergeWith(*edit)) {
      return;
    }
    commands_.push_back(std::move(edit));
    ++index_;
  }

  bool CanUndo() const { return index_ > 0; }
  bool CanRedo() const { return index_ < commands_.size(); }
  // Reverts / re-applies one command; no-ops when there is nothing to undo /
  // redo. Redo() may throw facework::Error only if the document was changed
  // behind the history's back.
  void Undo() {
    if (!CanUndo()) return;
    commands_[index_ - 1]->Undo(doc_);
    --index_;
  }
  void Redo() {
    if (!CanRedo()) return;
    commands_[index_]->Apply(doc_);
    ++index_;
  }

  // Texts of the command Undo() / Redo() would act on; empty if none.
  std::string UndoText() const { return CanUndo() ? commands_[index_ - 1]->Text() : std::string(); }
  std::string RedoText() const { return CanRedo() ? commands_[index_]->Text() : std::string(); }

  // Number of recorded commands, and how many of them are applied.
  size_t count() const { return commands_.size(); }
  size_t index() const { return index_; }
  // The applied commands, oldest first (e.g. to log what was done).
  std::vector<const Edit*> Applied() const {
    std::vector<const Edit*> out;
    for (size_t i = 0; i < index_; ++i) out.push_back(commands_[i].get());
    return out;
  }

  // Marks the current state as saved; IsClean() is true while the history is
  // back at it. A clean state discarded by a push can never be reached again.
  void SetClean() { clean_index_ = index_; }
  bool IsClean() const { return clean_index_ && *clean_index_ == index_; }

  // Forgets every command (the document keeps its current state, which
  // becomes the clean state).
  void Clear() {
    commands_.clear();
    index_ = 0;
    clean_index_ = 0;
  }

 private:
  Document* doc_;
  std::vector<std::unique_ptr<Edit>> commands_;
  size_t index_ = 0;
  std::optional<size_t> clean_index_ = 0;
};

}  // namespace facework

#endif  // FACEWORK_CORE_UNDO_HISTORY_H_
